# The two commands of the README. Both install what is missing, configure and build, then run.
BUILD ?= build
JOBS ?= 2
BUILD_TYPE ?= Release

.PHONY: all deps configure build demo test bench clean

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

clean:
	rm -rf $(BUILD)
