#pragma once
// The `eval` command's loading half: a simulated dataset and one run output, matched frame by
// frame into the records of eval/metrics.
#include <filesystem>
#include <map>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "eval/crispness.hpp"
#include "eval/metrics.hpp"
#include "eval/relative_pose_error.hpp"

namespace lidvel::io {

struct EvalOptions {
  int min_object_points = 10;       // a ground-truth object with fewer returns is not visible
  double match_fraction = 0.3;      // share of an object's returns a track must hold to match it
  double near_range_m = 40.0;       // the "within 40 m" subsets
  // The detection figures (TrackingCounts::recall, false moving claims): an object is moving at
  // this true speed, and counts from its visible frame warmup_frames + 1 on (the tracker reports
  // a track from its third update).
  double moving_speed_mps = 0.5;
  int warmup_frames = 3;
  eval::CrispnessOptions crispness;
};

// Issue 18's scope for the velocity and point figures: an object-frame within near_range_m whose
// track has been reported for warmup_frames frames before (its 4th frame on).
inline bool NearAfterWarmup(const eval::ObjectFrameRecord& r, const EvalOptions& o) {
  return r.range_m <= o.near_range_m && r.track_age >= o.warmup_frames;
}

struct RunEvaluation {
  std::string scenario, method;
  std::vector<eval::ObjectFrameRecord> records;
  std::vector<eval::ObjectSummary> objects;
  eval::TrackingCounts tracking;
  nlohmann::json timing;            // run.json's time_per_stage
  std::string ego_source = "ins";   // run.json's ego.source (runs written before it: ins)
  // OUT/ego.csv against gt/ego.csv at the processed frames' starts (runs without ego.csv: none).
  std::optional<eval::RelativePoseError> ego_rpe;
};

RunEvaluation EvaluateRun(const std::filesystem::path& dataset, const std::filesystem::path& run, const EvalOptions& o = {});

// metrics.json for a set of evaluations (grouped by method, then scenario) and a printed table.
nlohmann::ordered_json MetricsJson(const std::vector<RunEvaluation>& evals, const EvalOptions& o = {});
// One row per matched (object, frame): the raw material of every summary.
std::string RecordsCsv(const std::vector<RunEvaluation>& evals);
std::string MetricsTable(const std::vector<RunEvaluation>& evals, const EvalOptions& o = {});
// The ego-motion table: source and relative pose error per run.
std::string EgoTable(const std::vector<RunEvaluation>& evals);

}  // namespace lidvel::io
