# The two commands of the README. Both create the virtual environment on first use.
#   make book   install, execute every notebook (in place, timed), build the HTML book into _build/html
#   make test   install, run the unit tests and the notebook gate (nbval)
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed

.PHONY: book test setup notebooks html html-strict clean benchmark-inventory benchmark-predator-prey benchmark-kuramoto

setup: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing requirements.txt and the package into $(VENV) (log: $(VENV)/pip.log)"
	@start=$$(date +%s); \
	{ $(PY) -m pip install -r requirements.txt && $(PY) -m pip install --no-deps -e . ; } \
		> $(VENV)/pip.log 2>&1 || { tail -50 $(VENV)/pip.log; exit 1; }; \
	$(PY) -m pip check && echo "installed in $$(( $$(date +%s) - start )) s"
	@touch $@

notebooks: setup
	$(PY) tools/run_notebooks.py

html: setup
	$(VENV)/bin/jupyter-book build . --all

# What CI builds: warnings (broken references, missing glue keys, bad citations) are errors.
html-strict: setup
	$(VENV)/bin/jupyter-book build . --all -W -n --keep-going

book: notebooks html

test: setup
	$(PY) -m pytest

clean:
	rm -rf _build

# On demand, not in CI: idinn against neuralcontrol on the paper's inventory instances
# (idinn needs numpy >= 2, so it gets its own venv under benchmarks/).
benchmark-inventory: setup
	bash benchmarks/inventory/run.sh

# On demand, not in CI: Mesa's wolf-sheep model against this library's ABM (Mesa gets its own venv).
benchmark-predator-prey: setup
	bash benchmarks/predator_prey/run.sh

# On demand, not in CI: NODEC against the adjoint-gradient method on Kuramoto lattices, n = 400 to 10 000.
benchmark-kuramoto: setup
	bash benchmarks/kuramoto/run.sh
