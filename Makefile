# rehab: top-level entry points. `make demo` and `make test` are the whole quick start.
BUILD ?= build
JOBS ?= $(shell nproc)
OUT ?= out
FUZZ_SECONDS ?= 60

.PHONY: all deps configure build test fuzz demo bench results format clean

all: build

deps:
	./scripts/install-deps

configure: deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release

build: configure
	cmake --build $(BUILD) -j $(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS)

# libFuzzer targets of the device loader and the calibration readers (fuzz/README.md): a clang
# build with ASan and UBSan in build-fuzz/, then both targets side by side for FUZZ_SECONDS each
# from a copy of the committed corpus; fails on any crash.
fuzz: deps
	CC=clang CXX=clang++ cmake -S fuzz -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build build-fuzz -j $(JOBS)
	./fuzz/run build-fuzz $(FUZZ_SECONDS)

# The figures and tables of RESULTS.md with a 10-unit robustness table (a few minutes);
# `make results` runs the 50-unit one that docs/RESULTS.md holds (about 10 minutes on 2 cores).
demo: build
	$(BUILD)/bin/rehab reproduce --out $(OUT) --overwrite --units 10

# Regenerate the committed docs/RESULTS.md and its figures.
results: build
	$(BUILD)/bin/rehab reproduce --out $(OUT) --overwrite
	mkdir -p docs/fig
	cp $(OUT)/RESULTS.md docs/RESULTS.md
	cp $(OUT)/fig/*.png docs/fig/

bench: build
	$(BUILD)/bin/rehab_bench

format:
	find include src apps tests bench examples python -name '*.hpp' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD) $(OUT)
