PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv demo test lint clean chromium

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
# compile the models' numba integrator once, here, rather than in the first run
	$(BIN)/python -c "from pennaview.models import UnipennateWW, simulate; simulate(UnipennateWW.table1())"
	touch $(STAMP)

demo: venv
	$(BIN)/pennaview angle sample_images/phantom_right_20deg.png --mm-per-px 0.1 --overlay demo_overlay.png

# The browser tests drive Debian's chromium (never a downloaded browser); installed when the
# machine allows it (root and apt), else those tests are skipped and say why.
chromium:
	@command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || \
	  { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null); } || \
	  echo "chromium not installed: browser tests will be skipped (apt-get install chromium)"

test: venv chromium
	$(BIN)/lint-imports
	$(BIN)/python -m pytest -n 2 -q

clean:
	rm -rf $(VENV) build *.egg-info demo_overlay.png
