# The two commands of README.md: `make demo` and `make test`.
VENV ?= .venv
export VENV

.PHONY: demo test lint setup setup-test

setup:
	scripts/setup.sh

setup-test:
	scripts/setup.sh --test

demo: setup
	$(VENV)/bin/cadon-viz demo

test: setup-test
	$(VENV)/bin/ruff check cadon_viz tests bench scripts
	$(VENV)/bin/python -m pytest -q -p no:cacheprovider tests

lint: setup-test
	$(VENV)/bin/ruff check cadon_viz tests bench scripts
