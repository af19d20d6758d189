"""The jobs behind the CLI: each takes a checked config and returns its results; the CLI prints them."""
