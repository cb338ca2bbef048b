// libFuzzer target: the KITTI raw readers' text parsers (timestamps, OXTS records, calib files,
// tracking labels) and the published layout's name times. The first byte picks the parser.
#include "common/error.hpp"
#include "fuzz_util.hpp"
#include "io/kitti_raw.hpp"
#include "io/published_layout.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    int64_t ns = 0;
    switch (data[0] % 5) {
      case 0: lidvel::io::ParseKittiTime(text, &ns); break;
      case 1: lidvel::io::ParseOxts(text, "oxts.txt"); break;
      case 2: lidvel::io::ParseKittiTrackingLabels(text, "label_02.txt", lidvel::Iso3::Identity()); break;
      case 3: {
        const lidvel::io::KittiCalib calib(lidvel::fuzz::WriteScratch("calib.txt", data + 1, size - 1));
        calib.RigidRT("R", "T");
        calib.Values("P_rect_02", 12);
        break;
      }
      default: lidvel::io::ParseNameTime(text, &ns);
    }
  } catch (const lidvel::InputError&) {
  }
  return 0;
}
