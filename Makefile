# The two commands a new user needs; both install missing system packages first.
#   make render   renders the built-in canonical scene to ashade.png
#   make test     runs the whole test suite on lavapipe with validation on, Python's included
#
# Builds go to one target directory per machine (not ./target), shared by `make render`,
# `make test` and every clone, so the first build (about 3 minutes) is paid once per machine.
# Shaders compile with Debian's glslc; ASHADE_SHADERC=crate builds the shaderc crate from
# source instead (about 10 minutes more).

CARGO_TARGET_DIR ?= $(HOME)/.cache/ashade/target
export CARGO_TARGET_DIR
# Tests always run with the validation layer and count its messages.
TEST_ENV := ASHADE_VALIDATION=1
# The tests' fault hooks (ASHADE_FAULT) exist only in builds with this feature.
TEST_FEATURES := --workspace --features ashade/fault-injection,ashade-cli/fault-injection

OUT ?= ashade.png
BENCH_OUT ?= bench

.PHONY: deps render test install check-fresh cluster-test image bench bench-quick criterion mutants gallery lint

ifeq ($(ASHADE_SHADERC),crate)
FEATURES := --features ashade/shaderc-crate
endif

deps:
	@bash scripts/setup.sh

render: deps
	@bash scripts/build.sh
	@$(CARGO_TARGET_DIR)/debug/ashade render -o $(OUT)

test: deps
	@bash scripts/build.sh --tests $(TEST_FEATURES)
	$(TEST_ENV) cargo test $(TEST_FEATURES) $(FEATURES)
	@bash scripts/python-test.sh

# A release ashade in ~/.cargo/bin (on PATH where rustup installed cargo).
install: deps
	@echo "install: building a release ashade (about 3 minutes the first time)" >&2
	cargo install --path cli --locked $(FEATURES)

# The shader route from an empty target directory (CI runs this after `make test`).
check-fresh: deps
	@bash scripts/check-fresh.sh

# deploy/slurm.sbatch on a single-node Slurm cluster it starts and stops, and
# deploy/k8s-indexed-job.yaml validated and run as its pods would (a few minutes).
# The binary is the test build's (its fault hooks stay off), so after `make test` nothing
# is compiled again.
cluster-test: deps
	@bash scripts/build.sh $(TEST_FEATURES)
	@bash scripts/k8s-job-test.sh
	@bash scripts/cluster-test.sh

# deploy/Containerfile built with buildah and run with podman, no registry contacted (about
# 10 minutes the first time: the release binary and a debootstrapped Debian 12 base).
image: deps
	@bash scripts/image.sh

lint:
	cargo fmt --all -- --check
	python3 scripts/module-cycles.py
	cargo clippy --workspace --all-targets --features ashade/fault-injection,ashade-cli/fault-injection -- -D warnings

# Breaks one thing at a time, reports which tests and conform cases catch it, and writes docs/testing/mutants.md (about 45 minutes).
mutants: deps
	python3 scripts/mutants.py

# Regenerates the README's pictures.
gallery: deps
	@bash scripts/build.sh
	bash scripts/gallery.sh

# The speed/accuracy table and plot (docs/bench/ holds the committed run).
bench: deps
	@bash scripts/build.sh
	$(CARGO_TARGET_DIR)/debug/ashade bench -o $(BENCH_OUT)

bench-quick: deps
	@bash scripts/build.sh
	$(CARGO_TARGET_DIR)/debug/ashade bench --quick -o $(BENCH_OUT)

# Criterion benchmarks, built with the same profile as everything else (no second release build).
criterion: deps
	cargo bench --profile dev --bench frame
