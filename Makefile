# Set-up is part of every target: a fresh machine needs only python3.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: demo test bench long-run robustness clean

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test,ray]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/surgisim run laparoscope_centering --record recordings/laparoscope_centering.rrd --progress

test: $(STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadfile

bench: $(STAMP)
	$(BIN)/surgisim bench laparoscope_centering krupa_retrieval uncalibrated_reach alignment_task berry_navigation breathing_laparoscope endoscope_breathing heart_tracking --output bench-results.json

# Memory over 10 simulated minutes of centering and 5 of the endoscope (BENCHMARKS.md, "Long runs").
long-run: $(STAMP)
	$(BIN)/python scripts/long_run.py

# Long acceptance runs over seeds and conditions with surgisim sweep (ROBUSTNESS.md): hours on a
# 2-core machine. make robustness STUDIES="endoscope" ARGS="--seeds 0:2 --duration 5" for less.
robustness: $(STAMP)
	$(BIN)/python scripts/robustness.py $(STUDIES) $(ARGS)

clean:
	rm -rf $(VENV) recordings bench-results.json robustness
