"""``python -m pennaview`` runs the command line."""

from pennaview.cli import main

main()
