# Two entry points for a fresh machine: `make demo` and `make test`.
# Each creates .venv (Python 3.12 chosen by .python-version) if it is missing and installs the project.
PYTHON ?= python3.12
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-fast venv lint clean browser slurm

venv: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[workflow,test]'
	touch $(STAMP)

# The report browser test drives Debian's chromium through selenium. As root (CI, the dev machines)
# this installs chromium and chromium-driver when missing; elsewhere the test says why it is skipped.
browser:
	@if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing chromium and chromium-driver (apt-get) for the report browser test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null) \
	    || echo "warning: could not install chromium; the browser test will be skipped"; \
	else echo "note: chromium/chromedriver missing and not root: the report browser test will be skipped"; fi

# The SLURM test (tests/workflow/test_slurm.py) starts a one-node SLURM cluster in a scratch folder. As root
# this installs Debian's slurm-wlm and munge when missing; the test starts its own daemons (own munge socket,
# free ports) beside any the install started; elsewhere the test says why it is skipped.
slurm:
	@PATH="$$PATH:/usr/sbin:/sbin"; if command -v sbatch >/dev/null && command -v slurmctld >/dev/null && command -v slurmd >/dev/null \
	    && command -v munged >/dev/null; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null; then \
	  echo "installing slurm-wlm and munge (apt-get) for the SLURM test"; \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge >/dev/null) \
	    || echo "warning: could not install slurm-wlm and munge; the SLURM test will be skipped"; \
	else echo "note: SLURM/munge missing and not root: the SLURM test will be skipped"; fi

# every bundled patient (thesis models, TopCoW CT and MR label maps, the VMTK carotid surface) through the
# whole workflow; --keep-going: a patient that fails does not stop the others (the cohort report lists it)
demo: $(STAMP)
	@$(BIN)/snakemake --cores 2 --keep-going --snakefile Snakefile; status=$$?; \
	echo "Patient reports (self-contained, open offline in any browser):"; \
	for f in results/*/report.html; do case $$f in results/cohort/*) ;; *) echo "  $$PWD/$$f";; esac; done; \
	echo "Cohort report: $$PWD/results/cohort/report.html"; exit $$status

# on both cores (pytest-xdist): each test file on one worker, the files sharing a costly session fixture on
# the same one (tests/conftest.py); every test keeps its own scratch folders, ports and daemons
test: $(STAMP) browser slurm
	$(BIN)/python -m pytest -q -n 2 --dist loadgroup tests

# the inner loop: unit tests that run no workflow, no VMTK extraction and no solver in a subprocess
# (those are marked `slow`); under a minute on 2 cores. `make test` runs everything.
test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow" tests/unit

lint: $(STAMP)
	$(BIN)/snakemake --lint --snakefile Snakefile

clean:
	rm -rf results .snakemake
