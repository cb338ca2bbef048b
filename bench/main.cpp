#include <benchmark/benchmark.h>

#include "common/allocator.hpp"

// As in the lidvel binary: large buffers are reused, not re-faulted every iteration.
int main(int argc, char** argv) {
  lidvel::KeepLargeAllocations();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
