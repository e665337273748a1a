"""cine"""
