# where_pkg: `make demo` runs the main job, `make test` every test; both set up first.
.PHONY: setup demo test bench lint clean

setup:
	@tools/setup.sh

demo: setup
	@tools/env.sh where_demo

test: setup
	@tools/test.sh

bench: setup
	@tools/env.sh python3 bench/fusion_speed.py
	@tools/env.sh python3 bench/fusion_accuracy.py

lint:
	@tools/env.sh python3 -m flake8 --max-line-length=100 where_pkg test bench scripts

clean:
	rm -rf .ws
