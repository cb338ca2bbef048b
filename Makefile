# The two commands of the README. Both install what is missing, configure and build, then run.
BUILD ?= build
JOBS ?= 2
BUILD_TYPE ?= Release

# Sanitizer and fuzz builds live in their own directories, never mixed with $(BUILD).
ASAN_BUILD ?= build-asan
FUZZ_BUILD ?= build-fuzz
FUZZ_SECONDS ?= 20

.PHONY: all deps configure build demo test bench clean test-asan fuzz

all: build

deps:
	@bash scripts/install-deps.sh

$(BUILD)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)

configure: deps $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j$(JOBS)

# The demo also takes the bag path every real drive takes: the demo drive as a Livox bag, `info`,
# then `run` on the bag (tracks.csv, clouds/, result.bag for RViz / Foxglove).
demo: build
	$(BUILD)/lidvel demo -o $(BUILD)/demo
	$(BUILD)/lidvel -q simulate scenarios/demo.yaml -o $(BUILD)/demo-bag/dataset --bag --overwrite
	$(BUILD)/lidvel info $(BUILD)/demo-bag/dataset/drive.bag
	$(BUILD)/lidvel run $(BUILD)/demo-bag/dataset/drive.bag -o $(BUILD)/demo-bag/run --method fusion --detector cluster --overwrite
	@echo "result bag: $(BUILD)/demo-bag/run/result.bag (rviz -d rviz/lidvel.rviz, or open it in Foxglove)"

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

bench: build
	$(BUILD)/lidvel_bench

# The whole test suite built with AddressSanitizer + UndefinedBehaviorSanitizer; any report fails.
test-asan: deps
	cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DLIDVEL_SANITIZE=ON
	cmake --build $(ASAN_BUILD) -j$(JOBS)
	cd $(ASAN_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
	  ctest --output-on-failure -j$(JOBS)

# libFuzzer targets of every reader (fuzz/), built with clang, each run FUZZ_SECONDS in turn.
fuzz: deps
	CC=clang CXX=clang++ cmake -S fuzz -B $(FUZZ_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo
	cmake --build $(FUZZ_BUILD) -j$(JOBS)
	bash fuzz/run.sh $(FUZZ_BUILD) $(FUZZ_SECONDS)

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(FUZZ_BUILD)
