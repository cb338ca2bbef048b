#pragma once
// Everything the stages remember about one track between frames, in one record: the pipeline
// creates it when the track is born and drops it when the track ends (Pipeline::UpdateTracks).
#include <optional>
#include <vector>

#include "detect/best_view.hpp"
#include "detect/box_refine.hpp"
#include "fusion/camera_stage.hpp"
#include "velocity/scan_window.hpp"
#include "velocity/searches.hpp"

namespace lidvel::pipeline {

struct TrackMemory {
  // The centroid of its last points and the time it describes (the centroid baseline, and
  // lidar_with_centroid's inter-frame cue).
  std::optional<Vec3> last_centroid;
  double last_centroid_t = 0;
  // Its last raw object cloud (the held baseline).
  std::vector<Vec3> last_points;
  double last_points_t = 0;
  std::optional<fusion::CameraMemory> camera;       // its last image and returns (fusion)
  detect::CentreOffsetMemory refine;                // the refined centre's running offset
  detect::ViewSizes views;                          // its fitted boxes' extents (best_view)
  struct Motion {
    int run_on = 0, run_off = 0;                    // frames in a row moving / not moving by their own test
    bool claimed = false;                           // reported as moving (its points corrected)
  } motion;
  std::optional<velocity::SearchMemory> search;     // its last guess-free search (recovery)
  velocity::ScanWindow window;                      // its last frames' points (lidar_window_frames > 1)
};

}  // namespace lidvel::pipeline
