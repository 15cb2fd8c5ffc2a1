# The two commands of the README:   make demo   (set up if needed, then run the headless demo)
#                                   make test   (set up if needed, then run the test suite)
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
PKGS   := coman_description coman_ros coman_sim_bridge coman_impedance coman_wbc coman_bringup
STAMP  := $(VENV)/.coman-installed

.PHONY: demo test up install bench clean

$(STAMP): requirements.txt $(foreach p,$(PKGS),src/$(p)/setup.py)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.txt
	$(BIN)/python -m pip install -q --no-deps $(foreach p,$(PKGS),-e src/$(p))
	touch $@

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/coman demo

up: $(STAMP)
	$(BIN)/coman up

test: $(STAMP)
	$(BIN)/python -m pytest -q --durations=15 tests

bench: $(STAMP)
	$(BIN)/python bench/graph_realtime.py

clean:
	rm -rf $(VENV) out
