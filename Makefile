# sanm-transport. Each target bootstraps whatever is missing (scripts/bootstrap.sh).
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source scripts/env.sh

.PHONY: help setup demo test bench clean

help:
	@echo "make demo   - run the paper's comparison groups A-F, record bags, write reports/latest/"
	@echo "make test   - all tests"
	@echo "make bench  - every benchmark under bench/ (one 'name: value unit' line per figure)"
	@echo "make setup  - only build (.venv + ros2_ws)"

setup:
	@scripts/bootstrap.sh

demo: setup
	@$(ENV) && python -m sanm_bringup.demo $(DEMO_ARGS)

test: setup
	@$(ENV) && python -m pytest tests $(PYTEST_ARGS)

bench: setup
	@$(ENV) && for b in bench/bench_*.py; do python "$$b" || exit 1; done

clean:
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log ros2_ws/.sanm-build
