# A thin wrapper over the plain commands in README.md ("Without make"): each target runs one of them.
# Every target bootstraps .venv on a fresh machine by itself.
#
#   PYTHON=python3.12   the Python that creates .venv (>= 3.11; default python3)
#   VENV=path           where the environment goes (default .venv)
#   TORCH_SPEC=...      the torch requirement installed first (default torch==2.13.0)
#   TORCH_INDEX=URL     the package index torch comes from, e.g. PyTorch's CPU-only index (README: "PyTorch: CPU or CUDA");
#                       empty (the default) means pip's configured index

VENV        ?= .venv
PY          := $(VENV)/bin/python
STAMP       := $(VENV)/.installed
PYTHON      ?= python3
TORCH_SPEC  ?= torch==2.13.0
TORCH_INDEX ?=

.PHONY: demo test test-fast lint format book clean-book install assign lab release

install: $(STAMP)

$(STAMP): pyproject.toml
	@echo "setting up $(VENV) (once): about 2 GB of packages (torch, Jupyter Book, JupyterLab, ...); this takes a few minutes"
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing $(TORCH_SPEC)$(if $(TORCH_INDEX), from $(TORCH_INDEX))"
	$(PY) -m pip install -q $(if $(TORCH_INDEX),--index-url $(TORCH_INDEX)) "$(TORCH_SPEC)"
	@echo "installing msslam-teach and its extras (book, grading, lab, dev)"
	$(PY) -m pip install -q -e ".[book,grading,lab,dev]"
	# jsonschema imports rfc3987-syntax, when present, to check IRI strings nothing here
	# validates; it builds a grammar for seconds at import, which every notebook kernel,
	# every graded submission and every jupyter command paid through nbformat
	$(PY) -m pip uninstall -y -q rfc3987-syntax
	touch $(STAMP)
	@echo "$(VENV) is ready"

# the figure goes to demo.png in this folder; the table goes to the terminal
demo: $(STAMP)
	$(VENV)/bin/msslam-teach demo

# everything CI runs: the linter and formatter check, then every test (book build, browsers, tools)
test: lint
	$(PY) -m pytest -q -n 2 --dist loadgroup

# a contributor's fast lane: the tests that are not slow and need no browser or outside tool
test-fast: $(STAMP)
	$(PY) -m pytest -q -n 2 --dist loadgroup -m "not slow and not tool and not browser"

lint: $(STAMP)
	$(VENV)/bin/ruff check msslam_teach tests book/_ext
	$(VENV)/bin/ruff format --check msslam_teach tests book/_ext

# rewrite the code in the project's format (what `make lint` checks)
format: $(STAMP)
	$(VENV)/bin/ruff check --fix msslam_teach tests book/_ext
	$(VENV)/bin/ruff format msslam_teach tests book/_ext

book: $(STAMP)
	$(VENV)/bin/jupyter-book build book -W -n --keep-going

# regenerate exercises/<nn>_<topic>/ from every solutions/<nn>_<topic>.ipynb (otter assign)
assign: $(STAMP)
	$(PY) -m msslam_teach.grading assign solutions exercises

# students: JupyterLab on the exercises (without make: `.venv/bin/msslam-teach lab`)
lab: $(STAMP)
	$(VENV)/bin/msslam-teach lab exercises

# instructors: the student bundle (library, exercises, built book; nothing from solutions/)
RELEASE ?= dist/student
release: book
	rm -rf $(RELEASE) && mkdir -p $(dir $(RELEASE))
	$(VENV)/bin/msslam-teach release $(RELEASE) --book book/_build/html

clean-book:
	rm -rf book/_build
