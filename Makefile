# The two commands of the README. Both create the virtual environment on first use, from requirements.txt
# alone (it installs the package too, as Binder and Colab do).
#   make book   install, execute every notebook (in place, timed), build the HTML book into _build/html
#   make test   install, run the unit tests and the notebook gate (nbval)
# Both run JOBS notebooks at once (one per core), longest first, each kernel on one torch thread.
VENV   ?= .venv
PYTHON ?= python3
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
JOBS   ?= 2
# pytest-xdist: each notebook in one worker (its cells in order, one kernel), in the order book/conftest.py sets
XDIST  := -n $(JOBS) --dist loadfile --no-loadscope-reorder

.PHONY: book test test-strict setup notebooks html html-strict browser-test reproduce studies verify-studies clean bench benchmark-inventory benchmark-predator-prey benchmark-kuramoto benchmark-studies benchmark-plain

setup: $(STAMP)

$(STAMP): requirements.txt pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	@echo "installing requirements.txt and the package into $(VENV) (log: $(VENV)/pip.log)"
	@start=$$(date +%s); \
	$(PY) -m pip install -r requirements.txt > $(VENV)/pip.log 2>&1 || { tail -50 $(VENV)/pip.log; exit 1; }; \
	$(PY) -m pip check && echo "installed in $$(( $$(date +%s) - start )) s"
	@touch $@

notebooks: setup
	$(PY) tools/run_notebooks.py --jobs $(JOBS)

html: setup
	$(VENV)/bin/jupyter-book build . --all

# What CI builds: warnings (broken references, missing glue keys, bad citations) are errors.
html-strict: setup
	$(VENV)/bin/jupyter-book build . --all -W -n --keep-going

book: notebooks html

# The built book in a real browser (Selenium driving Debian's headless Chromium and its chromedriver, installed
# when missing): fails on a notebook page without its launch and download links, then on what a reader would see
# broken (tools/browser_check.py lists it: untypeset TeX, raw tables and labels, small or missing images, content
# wider than its column, broken links, console errors, any network request). Screenshots of every page, desktop
# and phone width, go to _build/screenshots/.
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)
browser-test: setup
	@[ -x /usr/bin/chromium ] && [ -x /usr/bin/chromedriver ] || { echo "installing chromium and its driver (apt-get)"; \
		$(SUDO) apt-get update -qq && $(SUDO) apt-get install -y -qq chromium chromium-driver > /dev/null; }
	$(PY) tools/check_site.py _build/html
	$(PY) tools/browser_check.py --site _build/html --screenshots _build/screenshots

# One section's computation outside Jupyter: make reproduce SECTION=3.3 (figures and results in _build/reproduce/)
reproduce: setup
	$(PY) -m neuralcontrol reproduce $(SECTION)

# On demand, not in CI: every seed study of the book on Dask (a LocalCluster, one single-threaded worker per core),
# resuming from the records in results/studies/: only missing seeds run. SCHEDULER=tcp://host:8786 runs them on a
# cluster; STUDY=name runs one. The book reads the records; it never reruns a study.
STUDY ?= all
studies: setup
	$(PY) -m neuralcontrol study $(STUDY) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

# On demand, not in CI: check the stored study records against the current code by re-running 2 seeds of each study
# whose code changed (about half an hour for all on 2 cores); records that reproduce are re-stamped, a study that
# does not is rerun. STUDY=name for one.
verify-studies: setup
	$(PY) -m neuralcontrol verify $(STUDY) $(if $(SCHEDULER),--scheduler $(SCHEDULER))

# The gate: unit tests, and every notebook executed by nbval, its checked cells compared as text and its
# recorded results compared with results/ within their reproduction tolerances (book/conftest.py).
test: setup
	$(PY) -m pytest $(XDIST)

# On the machine that recorded the committed outputs: every output as text, every recorded value bit for bit.
test-strict: setup
	$(PY) -m pytest $(XDIST) --reproduction=strict

clean:
	rm -rf _build

# On demand, not in CI: every benchmark, then benchmarks/summary.json, which the book's performance page shows.
bench: benchmark-predator-prey benchmark-inventory benchmark-kuramoto benchmark-studies benchmark-plain
	$(PY) benchmarks/collect.py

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

# On demand, not in CI: the seed-study engine with 1 and with 2 local Dask workers (speed-up), one study.
benchmark-studies: setup
	bash benchmarks/studies/run.sh

# On demand, not in CI: the baselines (CDI search and exact costs, the Pontryagin sweep, the §4 system, value
# iteration) against the plain numpy/scipy solutions a reader would write (benchmarks/plain/anchors.py).
benchmark-plain: setup
	bash benchmarks/plain/run.sh
