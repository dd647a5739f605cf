# auv-fleet: the two commands are `make mission` and `make test`.
# Every target bootstraps what it needs (tools/bootstrap.sh): .venv with pinned
# ROS 2 Jazzy wheels (or a system ROS 2, see README), then colcon build into install/.
SHELL := /bin/bash
SCENARIO ?= config/scenarios/paper_spiral.yaml
OUT ?= runs/$(basename $(notdir $(SCENARIO)))
PYTEST_ARGS ?=
RUN := tools/run.sh

.PHONY: all setup build test mission bench soak clean distclean

all: build

setup build:
	@tools/bootstrap.sh

test:
	@tools/bootstrap.sh
	@$(RUN) python -m pytest $(PYTEST_ARGS)

mission:
	@tools/bootstrap.sh
	@$(RUN) fleet_mission run $(SCENARIO) --out $(OUT)

bench:
	@tools/bootstrap.sh
	@$(RUN) python -m fleet_mission.bench --out runs/bench

clean:
	rm -rf build install log

distclean: clean
	rm -rf .venv runs
