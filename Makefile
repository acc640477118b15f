PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup demo test lint bench report report-check clean

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/pip install -q -c constraints.txt -e ".[test]"
	bash tools/install_browser.sh
	touch $(STAMP)

setup: $(STAMP)

demo: $(STAMP)
	$(BIN)/linkkb demo

test: $(STAMP)
	$(BIN)/python -m pytest

lint: $(STAMP)
	$(BIN)/python tools/lint_layers.py

bench: $(STAMP)
	$(BIN)/python benchmarks/import_time.py
	$(BIN)/python benchmarks/kb_ingest.py
	$(BIN)/python benchmarks/reasoners.py

report: $(STAMP)
	$(BIN)/python benchmarks/report.py

report-check: $(STAMP)
	$(BIN)/python benchmarks/report.py --check

clean:
	rm -rf $(VENV) build *.egg-info
