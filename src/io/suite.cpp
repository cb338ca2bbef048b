#include "io/suite.hpp"

#include <fmt/format.h>

#include "common/error.hpp"
#include "eval/metrics.hpp"
#include "io/eval_run.hpp"
#include "io/files.hpp"
#include "io/run_dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "io/generate.hpp"
#include "sim/library.hpp"

namespace lidvel::io {

std::vector<sim::Scenario> ResolveSuite(const std::string& name) {
  std::vector<sim::Scenario> out;
  if (fs::is_directory(name)) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(name))
      if (e.path().extension() == ".yaml" || e.path().extension() == ".yml") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) out.push_back(LoadScenario(f.string()));
    if (out.empty()) throw InputError(name, "", "", "no scenario YAML files in this directory");
    return out;
  }
  std::string known;
  for (const auto& [n, text] : sim::EmbeddedScenarios()) {
    known += (known.empty() ? "" : ", ") + n;
    const bool rotating = n.rfind("rotating/", 0) == 0, turning = n.rfind("turning/", 0) == 0;
    if ((name == "library" && n != "demo" && !rotating) || (name == "rotating" && rotating) ||
        (name == "turning" && turning) || n == name)
      out.push_back(ParseScenario(text, "<embedded " + n + ".yaml>"));
  }
  if (out.empty()) throw InputError(name, "", "suite", "neither a directory nor a known suite (library, rotating, " + known + ")");
  return out;
}

sim::Scenario EmbeddedScenario(const std::string& name) {
  for (const auto& [n, text] : sim::EmbeddedScenarios())
    if (n == name) return ParseScenario(text, "<embedded " + n + ".yaml>");
  throw InputError(name, "", "scenario", "not an embedded scenario");
}

namespace {

std::string Label(const std::string& method, const std::string& detector) {
  return detector == "oracle" ? method : method + "+" + detector;
}

std::string Row(const std::string& label, const eval::Summary& s, const eval::CrispSummary& c) {
  return fmt::format("| {} | {} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.3f} | {:.3f} | {:.3f} | {:.3f} | {:.1f} | {:.2f} |\n",
                     label, s.n, s.v_rmse, s.v_median, s.v_rmse_radial, s.v_rmse_tangential, 100 * s.mpe, 100 * s.mpe_raw,
                     100 * s.cde, s.nees, c.raw, c.corrected, c.truth, c.track_aligned, 100 * c.distance_error, s.iou);
}

constexpr const char* kHeader =
    "| method | n | v RMSE m/s | v median | radial RMSE | tangential RMSE | MPE cm | raw MPE cm | CDE cm | NEES | "
    "crisp raw | crisp corrected | crisp truth | crisp track-aligned | distance err % | 3D IoU |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";

// Issue 18's detection figures per method over every scenario, within 40 m: the recall of the
// visible moving objects after their warm-up, the moving claims that hold no moving object, the
// tracked boxes' 3D IoU, the velocity and point errors from a track's warm-up on, the detector's time.
std::string DetectionSection(const std::vector<RunEvaluation>& evals, const SuiteSettings& s) {
  const EvalOptions o;   // the ones EvaluateRun counted with
  std::string out = fmt::format("## Detection (all scenarios, within {:g} m, after {} frames of warm-up)\n\n| method | moving "
                                "object-frames | recall | moving claims | false moving claims (of which fragments) | 3D IoU | v RMSE m/s (warm tracks) | MPE cm "
                                "(warm tracks) | detect ms/frame |\n|---|---|---|---|---|---|---|---|---|\n",
                                o.near_range_m, o.warmup_frames);
  for (const auto& [method, det] : s.runs) {
    const std::string m = Label(method, det);
    eval::TrackingCounts tc;
    std::vector<eval::ObjectFrameRecord> near, warm;
    double detect_ms = 0;
    int runs = 0;
    for (const auto& e : evals) {
      if (e.method != m) continue;
      tc += e.tracking;
      for (const auto& r : e.records) {
        if (r.range_m <= o.near_range_m) near.push_back(r);
        if (NearAfterWarmup(r, o)) warm.push_back(r);
      }
      if (e.timing.contains("detect")) detect_ms += e.timing["detect"]["mean_ms"].get<double>(), ++runs;
    }
    const eval::Summary ws = eval::Summarize(warm);
    out += fmt::format("| {} | {} | {:.3f} | {} | {} ({:.1f} %; {}) | {:.3f} | {:.3f} | {:.2f} | {:.2f} |\n", m, tc.near_moving,
                       tc.recall(), tc.moving_claims, tc.moving_claims_false, 100 * tc.false_moving_fraction(),
                       tc.moving_claims_fragment, eval::Summarize(near).iou, ws.v_rmse, 100 * ws.mpe, runs ? detect_ms / runs : 0.0);
  }
  return out + "\n";
}

}  // namespace

std::string RunSuite(const std::vector<sim::Scenario>& scenarios, const fs::path& out, const SuiteSettings& s) {
  StagedDirectory staged(out, s.overwrite, s.kind, s.inputs);
  const fs::path root = staged.staging();
  std::vector<RunEvaluation> evals;
  for (const sim::Scenario& sc : scenarios) {
    const fs::path ds = root / "datasets" / sc.name;
    io::GenerateDataset(sc, ds, {false, s.progress});
    for (const auto& [m, det] : s.runs) {
      pipeline::PipelineOptions o = s.base;
      o.method = m;
      o.detector = det;
      const fs::path run = root / "runs" / sc.name / Label(m, det);
      RunSettings rs;
      rs.progress = s.progress;
      rs.recorded_dataset = fs::absolute(out / "datasets" / sc.name).string();  // where it lands on Commit()
      RunDataset(ds, run, o, rs);
      evals.push_back(EvaluateRun(ds, run));
      evals.back().method = Label(m, det);
    }
  }
  WriteTextAtomic(root / "metrics.json", MetricsJson(evals).dump(2) + "\n");
  WriteTextAtomic(root / "records.csv", RecordsCsv(evals));

  std::string report = "# lidvel suite report\n\nScenarios: ";
  for (size_t i = 0; i < scenarios.size(); ++i) report += (i ? ", " : "") + scenarios[i].name;
  report += fmt::format("; detector: oracle unless the method says +cluster.\n\nVelocity errors are over every matched (object, frame); MPE is the mean distance of "
                        "each corrected point to where that surface point truly was at the reference time; crispness (σ = 5 cm) "
                        "over windows of 10 frames of each object.\n\n");
  auto section = [&](const std::string& title, const std::function<bool(const eval::ObjectFrameRecord&)>& keep,
                     const std::function<bool(const std::string&)>& scen) {
    report += "## " + title + "\n\n" + kHeader;
    for (const auto& [method, det] : s.runs) {
      const std::string m = Label(method, det);
      std::vector<eval::ObjectFrameRecord> recs;
      std::vector<eval::ObjectSummary> objs;
      for (const auto& e : evals) {
        if (e.method != m || !scen(e.scenario)) continue;
        for (const auto& r : e.records)
          if (!keep || keep(r)) recs.push_back(r);
        objs.insert(objs.end(), e.objects.begin(), e.objects.end());
      }
      report += Row(m, eval::Summarize(recs), eval::SummarizeObjects(objs));
    }
    report += "\n";
  };
  section("All scenarios, all objects", nullptr, [](const std::string&) { return true; });
  section("All scenarios, cars within 40 m", [](const auto& r) { return r.cls == "car" && r.range_m <= 40.0; },
          [](const std::string&) { return true; });
  for (const sim::Scenario& sc : scenarios) {
    section(sc.name + ": all objects", nullptr, [&](const std::string& n) { return n == sc.name; });
    section(sc.name + ": cars within 40 m", [](const auto& r) { return r.cls == "car" && r.range_m <= 40.0; },
            [&](const std::string& n) { return n == sc.name; });
  }
  report += DetectionSection(evals, s);
  report += "## Tracking\n\n| scenario | method | visible object-frames | misses | false positives | ID switches | MOTA | recall ≤ 40 m | "
            "moving claims ≤ 40 m | false | of which fragments |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& e : evals)
    report += fmt::format("| {} | {} | {} | {} | {} | {} | {:.3f} | {:.3f} | {} | {} | {} |\n", e.scenario, e.method,
                          e.tracking.gt_object_frames, e.tracking.misses, e.tracking.false_positives, e.tracking.id_switches,
                          e.tracking.mota(), e.tracking.recall(), e.tracking.moving_claims, e.tracking.moving_claims_false,
                          e.tracking.moving_claims_fragment);
  report += "\n## Ego-motion\n\nOUT/ego.csv against gt/ego.csv at every frame start: relative pose error over 10 m "
            "segments (the KITTI odometry metric).\n\n| scenario | method | source | segments | translation % | max % | rotation °/m |\n|---|---|---|---|---|---|---|\n";
  for (const auto& e : evals)
    if (e.ego_rpe)
      report += fmt::format("| {} | {} | {} | {} | {:.3f} | {:.3f} | {:.4f} |\n", e.scenario, e.method, e.ego_source, e.ego_rpe->segments,
                            e.ego_rpe->translation_pct, e.ego_rpe->max_translation_pct, e.ego_rpe->rotation_deg_per_m);
  report += "\n## Time per stage (ms per frame, mean)\n\n| scenario | method | ego | odometry | detect | associate | camera_ego | velocity | track | undistort | frame |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& e : evals) {
    auto ms = [&](const char* k) { return e.timing.contains(k) ? e.timing[k]["mean_ms"].get<double>() : 0.0; };
    report += fmt::format("| {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} |\n", e.scenario,
                          e.method, ms("ego"), ms("odometry"), ms("detect"), ms("associate"), ms("camera_ego"), ms("velocity"),
                          ms("track"), ms("undistort"), ms("frame"));
  }
  WriteTextAtomic(root / "report.md", report);
  staged.Commit();
  return report;
}

}  // namespace lidvel::io
