# The two commands a new user needs; both install missing system packages first.
#   make render   renders the built-in canonical scene to ashade.png
#   make test     runs the whole test suite on lavapipe with validation on
#
# Builds go to one target directory per machine (not ./target), shared by `make render`,
# `make test` and every clone, so shaderc's ~10-minute source build is paid once per machine.

CARGO_TARGET_DIR ?= $(HOME)/.cache/ashade/target
export CARGO_TARGET_DIR
# Tests always run with the validation layer and count its messages.
TEST_ENV := ASHADE_VALIDATION=1

OUT ?= ashade.png
BENCH_OUT ?= bench

.PHONY: deps render test bench bench-quick criterion mutants gallery lint

deps:
	@bash scripts/setup.sh

render: deps
	cargo run --quiet -- render -o $(OUT)

test: deps
	$(TEST_ENV) cargo test

lint:
	cargo fmt --all -- --check
	cargo clippy --all-targets -- -D warnings

# Breaks one shading term at a time and reports which tests catch it (a few minutes).
mutants: deps
	python3 scripts/mutants.py

# Regenerates the README's pictures.
gallery: deps
	cargo build --quiet
	bash scripts/gallery.sh

# The speed/accuracy table and plot (docs/bench/ holds the committed run).
bench: deps
	cargo run --quiet -- bench -o $(BENCH_OUT)

bench-quick: deps
	cargo run --quiet -- bench --quick -o $(BENCH_OUT)

# Criterion benchmarks, built with the same profile as everything else (no second shaderc build).
criterion: deps
	cargo bench --profile dev --bench frame
