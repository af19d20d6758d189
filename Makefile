# ristool: run `make help` for the targets.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TORCH_VERSION := 2.13.0
PROFILE ?= quick

.DEFAULT_GOAL := help
.PHONY: help install test test-all lint bench reproduce clean

help: ## list the targets
	@grep -hE '^[a-zA-Z_-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-10s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==$(TORCH_VERSION)
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

install: $(STAMP) ## create .venv (torch $(TORCH_VERSION) first, then ristool editable with the dev extra)

test: $(STAMP) ## run the default test suite (slow tests left out)
	$(BIN)/python -m pytest -q

test-all: $(STAMP) ## run every test, the slow ones included
	$(BIN)/python -m pytest -q -m ''

lint: $(STAMP) ## ruff and mypy
	$(BIN)/ruff check ristool tests
	$(BIN)/ruff format --check ristool tests
	$(BIN)/mypy ristool

bench: $(STAMP) ## speed of the batched paths on this machine: prints a table, writes results/bench/bench.csv
	$(BIN)/python -m ristool.bench

reproduce: $(STAMP) ## the main job (PROFILE=quick|paper): for now, ZF and random-RIS evaluations of the Fig. 2 setting
	$(BIN)/ristool evaluate method=zf profile=$(PROFILE) output_dir=results/reproduce/zf
	$(BIN)/ristool evaluate method=random profile=$(PROFILE) output_dir=results/reproduce/random

clean: ## remove .venv, caches and everything under results/ except its README
	rm -rf $(VENV) .pytest_cache .ruff_cache .mypy_cache .hypothesis *.egg-info
	find results -mindepth 1 ! -name README.md -exec rm -rf {} +
	find . -name __pycache__ -type d -prune -exec rm -rf {} +
