# OpenMaster: the two commands.
#   make demo   installs dependencies, builds (release) and runs the main job
#   make test   installs dependencies, builds with ASan+UBSan (warnings are errors) and runs every test
#   make bench  builds in release mode and runs every benchmark, printing figures
#   make soak   builds in release mode and runs the 2-hour fault-injected soak (scripts/soak)
#   make fuzz   builds every libFuzzer target with clang and runs each for FUZZ_SECONDS (fuzz/run.sh)
# Each target does its own set-up on a fresh Debian 12 machine.

JOBS ?= $(shell nproc)
CMAKE ?= cmake
RELEASE_DIR := build/release
TEST_DIR := build/test
DEMO_ARGS ?=

.PHONY: all deps release release-all test-build demo test bench soak fuzz clean format

all: release

deps:
	@scripts/install-deps

release: deps
	@$(CMAKE) -S . -B $(RELEASE_DIR) -G Ninja -DCMAKE_BUILD_TYPE=Release \
	  -DOPENMASTER_BUILD_TESTS=OFF -DOPENMASTER_BUILD_BENCH=ON >/dev/null
	@$(CMAKE) --build $(RELEASE_DIR) -j $(JOBS) --target openmaster

release-all: release
	@$(CMAKE) --build $(RELEASE_DIR) -j $(JOBS)

test-build: deps
	@$(CMAKE) -S . -B $(TEST_DIR) -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
	  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1" \
	  -DOPENMASTER_SANITIZE=ON -DOPENMASTER_WERROR=ON -DOPENMASTER_BUILD_BENCH=OFF >/dev/null
	@$(CMAKE) --build $(TEST_DIR) -j $(JOBS)

demo: release
	@scripts/demo $(RELEASE_DIR) $(DEMO_ARGS)

# Runs every test, then prints how many were skipped or not run (tests/harness/ctest_skips.sh,
# from ctest's JUnit file): with CI=true (.ci/run) any skip fails the target, even when every test
# that ran passed. A missing tool (Chromium, node, npm packages, the built page) fails its tests.
test: test-build
	@junit=$(abspath $(TEST_DIR))/ctest-junit.xml; rm -f "$$junit"; \
	  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir $(TEST_DIR) --output-on-failure -j $(JOBS) --output-junit "$$junit"; \
	  rc=$$?; tests/harness/ctest_skips.sh "$$junit" || rc=1; exit $$rc

bench: release-all
	@scripts/bench $(RELEASE_DIR)

SOAK_ARGS ?=
soak: release
	@scripts/soak --build $(RELEASE_DIR) $(SOAK_ARGS)

FUZZ_SECONDS ?= 60
fuzz: deps
	@FUZZ_SECONDS=$(FUZZ_SECONDS) fuzz/run.sh

format:
	@git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

clean:
	rm -rf build
