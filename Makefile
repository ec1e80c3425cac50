# make test: on a fresh machine with only python3, build .venv and run the whole suite.
# make demo DEMO_ARGS=--force replaces earlier results in demo_output/.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

export ROS_DOMAIN_ID ?= 87
export ROS_AUTOMATIC_DISCOVERY_RANGE ?= LOCALHOST
export ROS_PYTHON_CHECK_FIELDS ?= 1

.PHONY: test demo bench venv clean

venv: $(STAMP)

$(STAMP): setup.py requirements-ros.txt requirements-dev.txt
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -r requirements-ros.txt -r requirements-dev.txt
	$(BIN)/pip install -q -e .
	touch $(STAMP)

test: $(STAMP)
	$(BIN)/python -m pytest -q test

demo: $(STAMP)
	$(BIN)/rotor-dynamics-demo --output demo_output $(DEMO_ARGS)

bench: $(STAMP)
	$(BIN)/python bench/bench_rhs.py

clean:
	rm -rf $(VENV) build install log demo_output
