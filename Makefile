# The project's front door. Both targets do all set-up on a fresh Debian 12
# machine (scripts/bootstrap installs what is missing, configures and builds).
BUILD_DIR ?= build
SEAMNAV_LISTEN ?= 127.0.0.1:50051
export BUILD_DIR

.PHONY: run test build bench asan fuzz format clean demo mutants

build:
	scripts/bootstrap

# The service with its embedded defaults: ./var/seamnav.db (created, the demo
# campus map imported on first start), 127.0.0.1:50051, in the foreground.
# Builds only the server and the command line (not the test suite). Calls
# need an API key: the admin key is made on first start in var/admin.key
# (export SEAMNAV_API_KEY_FILE=var/admin.key for the command line).
run:
	SEAMNAV_TARGETS="seamnav-server seamnav" scripts/bootstrap
	mkdir -p var
	$(BUILD_DIR)/server/seamnav-server --listen $(SEAMNAV_LISTEN) --db var/seamnav.db \
	  --admin-key-file var/admin.key

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j 2

# A server on a free loopback port, two simulated walks through it (the mixed
# route and a door start), their GPX and GeoJSON exports and pictures in
# var/demo/ (scripts/demo says what is where).
demo: build
	scripts/demo

# The mutation check (tests/mutants/README.md): each listed one-line bug is
# applied, its module rebuilt and its tests run; the killed/survived table and
# the score. Takes minutes; MUTANTS_ARGS passes options (--only ID, --full).
mutants: build
	scripts/mutants $(MUTANTS_ARGS)

bench: build
	$(BUILD_DIR)/bench/seamnav_core_bench

# The test suite under AddressSanitizer and UndefinedBehaviorSanitizer.
asan:
	BUILD_DIR=build-asan BUILD_TYPE=Debug SEAMNAV_CMAKE_ARGS="-DSEAMNAV_SANITIZE=ON -DSEAMNAV_BUILD_BENCH=OFF" scripts/bootstrap
	ctest --test-dir build-asan --output-on-failure -j 2

# The libFuzzer targets (fuzz/, clang 14 in build-fuzz), each for FUZZ_SECONDS
# (default 60) from the seed corpus; crashes in build-fuzz/crashes/<target>/.
# FUZZ_ARGS passes target names or options (scripts/fuzz says which).
fuzz:
	scripts/fuzz $(FUZZ_ARGS)

format:
	git ls-files '*.h' '*.cc' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR) build-asan build-fuzz
