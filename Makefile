# capgrasp: the two commands are `make demo` and `make test`; see README.md.
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
DEMO_DIR ?= $(BUILD_DIR)/demo
SH3F_DIR ?= /usr/share/sweethome3d/furniture
BIN = $(BUILD_DIR)

.PHONY: all deps configure build test demo bench clean

all: build

deps:
	./tools/install-deps.sh

configure: | deps
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD_DIR) -j$(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j$(JOBS) --timeout 600

# The demo: real household objects from Debian's sweethome3d-furniture (CC0 / CC-BY), at their
# real size, built into a release; then a robot-like sensor view of one of them.
demo: build
	./tools/demo.sh "$(BIN)" "$(DEMO_DIR)" "$(SH3F_DIR)"

bench: build
	./tools/bench.sh "$(BIN)"

clean:
	rm -rf $(BUILD_DIR)
