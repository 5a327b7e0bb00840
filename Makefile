# Two commands for a newcomer: `make demo` and `make test`. Both bootstrap first (idempotent).
SHELL := /bin/bash
.DEFAULT_GOAL := help
PYTEST_ARGS ?=

.PHONY: help bootstrap build demo test bench clean

help:
	@echo "make demo       bootstrap if needed, then run the paper's scenarios and write the report"
	@echo "make test       bootstrap if needed, then run every test"
	@echo "make bootstrap  create ros_ws/venv (pinned wheels) and colcon-build src/ into ros_ws/install"
	@echo "make bench      run the benchmarks and rewrite BENCHMARKS.md"

bootstrap:
	@bash scripts/setup.sh

build: bootstrap

demo: bootstrap
	@bash scripts/demo.sh

test: bootstrap
	@bash scripts/test.sh $(PYTEST_ARGS)

bench: bootstrap
	@source env.sh && python -m finger_bringup.bench

clean:
	rm -rf ros_ws/build ros_ws/install ros_ws/log runs
