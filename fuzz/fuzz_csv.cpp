// libFuzzer target: every CSV reader (poses, ground-truth objects, tracks) and the generic
// CsvReader on arbitrary bytes. The first byte picks the reader, the rest is the file.
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/csv.hpp"
#include "io/dataset.hpp"
#include "io/run_output.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string path = lidvel::fuzz::WriteScratch("fuzz.csv", data + 1, size - 1);
  try {
    switch (data[0] % 4) {
      case 0: lidvel::io::ReadPosesCsv(path); break;
      case 1: lidvel::io::ReadObjectsCsv(path); break;
      case 2: lidvel::io::ReadTracksCsv(path); break;
      default: {
        lidvel::io::CsvReader csv(path, {"frame", "t0", "t1", "lidar", "image"});
        while (csv.Next()) {
          csv.Integer("frame");
          csv.Number("t0");
          csv.Text("lidar");
        }
      }
    }
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
