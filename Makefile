# where_pkg: `make demo` runs the main job, `make test` every test; both set up first.
.PHONY: setup demo demo-offline test bench eval eval-shift lint clean

setup:
	@tools/setup.sh

# psn.launch on the simulated paper PSN, watched live; DURATION=seconds (default 20).
demo: setup
	@tools/env.sh where_psn_demo

# The same without ROS: the paper's figures and a simulated walk through where_fuse.
demo-offline: setup
	@tools/env.sh where_demo

# Every tier (TIER=rostest, core, master or netns: that one alone; setup.cfg says which is
# which).
TIER ?= all
test: setup
	@TIER=$(TIER) tools/test.sh

# Speed figures, written to docs/benchmarks.md (about 5-10 minutes).
bench: setup
	@tools/env.sh python3 tools/bench.py

# Accuracy: the default where_eval suite, tables on stdout, CSV and plots in eval_out/.
eval: setup
	@tools/env.sh where_eval run

# Domain shift: every method on errors it does not assume (config/eval/shift.yaml).
eval-shift: setup
	@tools/env.sh where_eval run shift

# flake8's settings and what it checks are in setup.cfg (the lint test runs the same).
lint:
	@tools/env.sh python3 -m flake8

clean:
	rm -rf .ws
