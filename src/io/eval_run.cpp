#include "io/eval_run.hpp"

#include <fmt/format.h>
#include <fstream>
#include <set>

#include "common/error.hpp"
#include "common/interrupt.hpp"
#include "ego/ego_motion.hpp"
#include "geometry/trajectories.hpp"
#include "io/dataset.hpp"
#include "io/options_yaml.hpp"
#include "io/run_output.hpp"
#include "undistort/undistort.hpp"

namespace lidvel::io {

namespace {

Iso3 ObjectPose(const Box3& b) { return MakePose(b.bottom_center, Eigen::AngleAxisd(b.yaw, Vec3::UnitZ()).toRotationMatrix()); }

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw InputError(p.string(), "", "", "cannot open file");
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw InputError(p.string(), "", "", std::string("not valid JSON: ") + e.what());
  }
}

// What an evaluation needs of the dataset and the run, loaded once.
struct EvalInputs {
  const Dataset& ds;
  const fs::path& dataset_dir;
  const fs::path& run_dir;
  const EvalOptions& o;
  pipeline::PipelineOptions run_options;   // as run.json records them
  PoseStream poses;                        // the raw cloud as the run saw it: the same poses, in the truth's world
  Trajectories truth;
  std::map<int, std::vector<TrackRow>> tracks_by_frame;
  std::map<int, int> track_first_frame;    // per track id, the frame of its first row
  // An odometry run's world is the body frame at its first pose; the truth's world is the
  // scenario's. The run is carried into the truth's world by the one transform that makes its
  // first pose the true one: whatever drifts after that counts as error.
  bool odometry = false;
  Iso3 T_gt_run = Iso3::Identity();
  std::optional<PoseStream> run_poses;     // OUT/ego.csv, when the run wrote one
};

// The run's poses (ego.csv) and, for an odometry run, the alignment of its world to the truth's;
// the poses the raw cloud is rebuilt with; the tracks carried into the truth's world.
void LoadRunEgo(EvalInputs& in, const RunEvaluation& ev) {
  const fs::path ego_csv = in.run_dir / "ego.csv";
  in.odometry = ev.ego_source == "odometry";
  if (in.odometry && !fs::exists(ego_csv)) throw InputError(ego_csv.string(), "", "", "an odometry run must hold its poses (ego.csv)");
  if (fs::exists(ego_csv)) in.run_poses = PoseStream(ReadPosesCsv(ego_csv.string()));
  if (in.odometry) {
    in.T_gt_run = in.ds.gt_ego().At(in.run_poses->begin_time()) * in.run_poses->samples().front().T.inverse();
    std::vector<StampedPose> aligned = in.run_poses->samples();
    for (StampedPose& p : aligned) p.T = in.T_gt_run * p.T;
    in.poses = PoseStream(std::move(aligned));
  } else {
    in.poses = ego::SmoothPoses(in.ds.poses(), in.run_options.ego.smoothing_window_s);
  }
  const Mat3 R = in.T_gt_run.linear();
  for (TrackRow r : ReadTracksCsv((in.run_dir / "tracks.csv").string())) {
    if (in.odometry) {
      r.box = Transformed(in.T_gt_run, r.box);
      r.refit = Transformed(in.T_gt_run, r.refit);
      r.velocity = R * r.velocity;
      r.covariance = R * r.covariance * R.transpose();
    }
    const auto first = in.track_first_frame.try_emplace(r.track_id, r.frame).first;
    first->second = std::min(first->second, r.frame);
    in.tracks_by_frame[r.frame].push_back(r);
  }
}

struct PerObject {
  eval::ObjectSummary summary;
  std::vector<std::vector<Vec3>> raw, corrected, truth_corr, track_aligned;
  int last_track = -1;
};

// One frame's clouds: the raw (ego-undistorted) one, the run's corrected one by input index, and
// the track of each point.
struct FrameClouds {
  PointCloud raw;
  std::vector<int32_t> labels;
  std::vector<Vec3> corrected;
  std::vector<int32_t> point_track;
};

FrameClouds LoadFrameClouds(const EvalInputs& in, size_t k, const fs::path& cloud_path) {
  const FrameRecord& f = in.ds.frames()[k];
  FrameClouds c;
  c.raw = ego::ToWorld(in.ds.LoadCloud(k), f.t0, f.t1, in.poses, in.ds.info().T_B_L, in.run_options.ego);
  c.labels = in.ds.LoadLabels(k);
  if (c.labels.size() != c.raw.size())
    throw InputError((in.dataset_dir / "gt" / "labels" / (FrameName(f.frame) + ".bin")).string(), "frame " + std::to_string(f.frame),
                     "", "label count differs from the frame's point count");
  const CorrectedCloud cc = ReadCorrectedCloud(cloud_path.string());
  c.corrected.assign(c.raw.size(), Vec3::Zero());
  c.point_track.assign(c.raw.size(), -1);
  for (size_t i = 0; i < cc.xyz.size(); ++i) {
    if (cc.index[i] >= c.raw.size()) throw InputError(cloud_path.string(), "point " + std::to_string(i), "index", "out of range");
    c.corrected[cc.index[i]] = in.odometry ? Vec3(in.T_gt_run * cc.xyz[i]) : cc.xyz[i];
    c.point_track[cc.index[i]] = cc.track[i];
  }
  return c;
}

// The track holding most of the object's returns, not yet matched in this frame; -1 without one.
int BestTrack(const std::vector<int>& idx, const FrameClouds& c, const std::set<int>& matched, int* best_votes) {
  std::map<int, int> votes;
  for (int i : idx)
    if (c.point_track[i] >= 0) ++votes[c.point_track[i]];
  int best = -1;
  *best_votes = 0;
  for (const auto& [t, v] : votes)
    if (v > *best_votes && !matched.count(t)) best = t, *best_votes = v;
  return best;
}

// The record of one object matched to a track in one frame, and its clouds in the object's frame;
// gt_v: the truth at the time the track's velocity describes. False when none of its points has a
// truth pose.
bool RecordObject(const EvalInputs& in, const FrameRecord& f, int id, const std::vector<int>& idx, const FrameClouds& c,
                  const ObjectState& gt_ref, const std::optional<ObjectState>& gt_v, const TrackRow& tr, const Vec3& sensor,
                  PerObject& po, RunEvaluation& ev) {
  const Iso3 T_ref = ObjectPose(gt_ref.box);
  const Iso3 T_ref_inv = T_ref.inverse();
  const Iso3 T_track_inv = ObjectPose(tr.box).inverse();
  std::vector<Vec3> raw_o, corr_o, truth_o, track_o, corr_w, truth_w;
  std::vector<std::pair<double, double>> by_reach;   // (distance from the centre, point error)
  double mpe = 0, mpe_raw = 0;
  for (int i : idx) {
    const auto gt_i = in.truth.At(id, f.t0 + c.raw.t[i]);
    if (!gt_i) continue;
    // Where this surface point was at t_ref: carried with the object's true rigid motion.
    const Vec3 p_true = T_ref * (ObjectPose(gt_i->box).inverse() * c.raw.xyz[i]);
    mpe += (c.corrected[i] - p_true).norm();
    by_reach.emplace_back((T_ref_inv * p_true).head<2>().norm(), (c.corrected[i] - p_true).norm());
    mpe_raw += (c.raw.xyz[i] - p_true).norm();
    raw_o.push_back(T_ref_inv * c.raw.xyz[i]);
    corr_o.push_back(T_ref_inv * c.corrected[i]);
    truth_o.push_back(T_ref_inv * p_true);
    track_o.push_back(T_track_inv * c.corrected[i]);
    corr_w.push_back(c.corrected[i]);
    truth_w.push_back(p_true);
  }
  if (corr_w.empty()) return false;
  eval::ObjectFrameRecord rec;
  rec.scenario = ev.scenario;
  rec.frame = f.frame;
  rec.gt_id = id;
  rec.cls = gt_ref.cls;
  rec.track_id = tr.track_id;
  const Vec3 centre = gt_ref.box.center();
  rec.range_m = (centre - sensor).norm();
  rec.radial = (centre - sensor).normalized();
  rec.v_est = tr.velocity;
  rec.v_gt = gt_v ? gt_v->velocity : gt_ref.velocity;
  rec.covariance = tr.covariance;
  rec.iou = Iou3d(tr.box, gt_ref.box);
  rec.points = static_cast<int>(corr_w.size());
  rec.mpe = mpe / corr_w.size();
  rec.mpe_raw = mpe_raw / corr_w.size();
  rec.cde = eval::Chamfer(corr_w, truth_w);
  // The far corners: where a yaw rate left out shows most.
  std::sort(by_reach.begin(), by_reach.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  const size_t far = std::max<size_t>(1, by_reach.size() / 5);
  for (size_t k = 0; k < far; ++k) rec.far_error += by_reach[k].second / static_cast<double>(far);
  rec.yaw_rate_est = tr.yaw_rate;
  rec.yaw_rate_variance = tr.yaw_rate_variance;
  rec.yaw_rate_gt = gt_v ? gt_v->yaw_rate : gt_ref.yaw_rate;
  rec.moving_claim = tr.corrected;
  rec.track_age = f.frame - in.track_first_frame.at(tr.track_id);
  ev.records.push_back(rec);
  const double frame_dt = 1.0 / in.ds.info().frame_rate_hz;
  po.summary.distance_est_m += tr.velocity.norm() * frame_dt;
  po.summary.distance_gt_m += rec.v_gt.norm() * frame_dt;
  po.raw.push_back(raw_o);
  po.corrected.push_back(corr_o);
  po.truth_corr.push_back(truth_o);
  po.track_aligned.push_back(track_o);
  return true;
}

// Whether most of a track's returns this frame are one moving object's (a fragment of it).
bool OnMovingObject(const FrameClouds& c, int track_id, const std::set<int>& moving_ids) {
  std::map<int, int> votes;
  int n = 0;
  for (size_t i = 0; i < c.point_track.size(); ++i)
    if (c.point_track[i] == track_id) ++n, ++votes[c.labels[i]];
  for (const auto& [id, v] : votes)
    if (id > 0 && moving_ids.count(id) && 2 * v > n) return true;
  return false;
}

void EvaluateFrame(const EvalInputs& in, size_t k, std::map<int, PerObject>& objects, RunEvaluation& ev) {
  const FrameRecord& f = in.ds.frames()[k];
  const fs::path cloud_path = in.run_dir / "clouds" / (FrameName(f.frame) + ".pcd");
  if (!fs::exists(cloud_path)) return;  // skipped by the run
  const double t_ref = undistort::ReferenceTime(in.run_options.undistort, f.t0, f.t1);
  // The tracks' velocity is the filter's at its measurement time, mid-frame (the box is moved to
  // t_ref, the velocity is not): it is compared with the truth at that time.
  const double t_velocity = 0.5 * (f.t0 + f.t1);
  const FrameClouds c = LoadFrameClouds(in, k, cloud_path);
  const Vec3 sensor = (in.ds.gt_ego().At(f.t0) * in.ds.info().T_B_L).translation();
  std::map<int, std::vector<int>> by_object;
  for (size_t i = 0; i < c.labels.size(); ++i)
    if (c.labels[i] > 0) by_object[c.labels[i]].push_back(static_cast<int>(i));
  const auto it = in.tracks_by_frame.find(f.frame);
  static const std::vector<TrackRow> kNone;
  const std::vector<TrackRow>& frame_tracks = it != in.tracks_by_frame.end() ? it->second : kNone;
  std::set<int> matched_tracks, on_moving;   // the tracks matched this frame; those on a moving object
  std::set<int> moving_ids;                  // the visible objects moving this frame
  for (const auto& [id, idx] : by_object) {
    if (static_cast<int>(idx.size()) < in.o.min_object_points) continue;
    const auto gt_ref = in.truth.At(id, t_ref);
    if (!gt_ref) continue;
    PerObject& po = objects[id];
    po.summary.scenario = ev.scenario;
    po.summary.gt_id = id;
    po.summary.cls = gt_ref->cls;
    ++po.summary.frames_visible;
    ++ev.tracking.gt_object_frames;
    const auto gt_v = in.truth.At(id, t_velocity);
    const bool moving = (gt_v ? gt_v->velocity : gt_ref->velocity).head<2>().norm() >= in.o.moving_speed_mps;
    if (moving) moving_ids.insert(id);
    const bool counted = moving && po.summary.frames_visible > in.o.warmup_frames &&
                         (gt_ref->box.center() - sensor).head<2>().norm() <= in.o.near_range_m;
    ev.tracking.near_moving += counted;
    int best_votes = 0;
    const int best = BestTrack(idx, c, matched_tracks, &best_votes);
    const TrackRow* tr = nullptr;
    for (const auto& row : frame_tracks)
      if (row.track_id == best) tr = &row;
    if (!tr || best_votes < in.o.match_fraction * idx.size()) {
      ++ev.tracking.misses;
      continue;
    }
    matched_tracks.insert(best);
    if (moving) on_moving.insert(best);
    ev.tracking.near_moving_found += counted;
    ++ev.tracking.matched;
    ++po.summary.frames_tracked;
    if (po.last_track >= 0 && po.last_track != best) {
      ++po.summary.id_switches;
      ++ev.tracking.id_switches;
    }
    po.last_track = best;
    RecordObject(in, f, id, idx, c, *gt_ref, gt_v, *tr, sensor, po, ev);
  }
  for (const auto& row : frame_tracks) {
    if (!row.corrected) continue;
    if (!matched_tracks.count(row.track_id)) ++ev.tracking.false_positives;
    if ((row.box.center() - sensor).head<2>().norm() > in.o.near_range_m) continue;
    ++ev.tracking.moving_claims;
    if (on_moving.count(row.track_id)) continue;
    ++ev.tracking.moving_claims_false;
    ev.tracking.moving_claims_fragment += OnMovingObject(c, row.track_id, moving_ids);
  }
}

}  // namespace

RunEvaluation EvaluateRun(const fs::path& dataset_dir, const fs::path& run_dir, const EvalOptions& o) {
  const Dataset ds = Dataset::Open(dataset_dir);
  if (ds.gt_objects().empty() || ds.gt_ego().empty())
    throw InputError((dataset_dir / "gt").string(), "", "", "no ground truth: eval needs a simulated dataset");
  const fs::path run_json = run_dir / "run.json";
  const nlohmann::json run = ReadJson(run_json);
  EvalInputs in{ds, dataset_dir, run_dir, o, OptionsFromRunJson(run, run_json.string()), {}, Trajectories(ds.gt_objects()), {}, {}, false, Iso3::Identity(), {}};
  RunEvaluation ev;
  ev.scenario = ds.info().name.empty() ? dataset_dir.filename().string() : ds.info().name;
  ev.method = in.run_options.method;
  ev.timing = run.contains("time_per_stage") ? run["time_per_stage"] : nlohmann::json::object();
  if (run.contains("ego") && run["ego"].contains("source") && run["ego"]["source"].is_string())
    ev.ego_source = run["ego"]["source"].get<std::string>();
  LoadRunEgo(in, ev);
  std::map<int, PerObject> objects;
  std::vector<Iso3> ego_est, ego_gt;
  for (size_t k = 0; k < ds.frames().size(); ++k) {
    ThrowIfInterrupted();
    const FrameRecord& f = ds.frames()[k];
    if (in.run_poses && in.run_poses->Covers(f.t0) && fs::exists(run_dir / "clouds" / (FrameName(f.frame) + ".pcd"))) {
      ego_est.push_back(in.run_poses->At(f.t0));
      ego_gt.push_back(ds.gt_ego().At(f.t0));
    }
    EvaluateFrame(in, k, objects, ev);
  }
  if (ego_est.size() >= 2) ev.ego_rpe = eval::SegmentRelativePoseError(ego_est, ego_gt);
  for (auto& [id, po] : objects) {
    po.summary.crisp_raw = eval::WindowedCrispness(po.raw, o.crispness);
    po.summary.crisp_corrected = eval::WindowedCrispness(po.corrected, o.crispness);
    po.summary.crisp_truth = eval::WindowedCrispness(po.truth_corr, o.crispness);
    po.summary.crisp_track_aligned = eval::WindowedCrispness(po.track_aligned, o.crispness);
    ev.objects.push_back(po.summary);
  }
  return ev;
}

namespace {

nlohmann::ordered_json SummaryJson(const eval::Summary& s) {
  return {{"n", s.n},          {"v_rmse", s.v_rmse},   {"v_median", s.v_median}, {"v_rmse_radial", s.v_rmse_radial},
          {"v_rmse_tangential", s.v_rmse_tangential}, {"mpe", s.mpe},         {"mpe_raw", s.mpe_raw},
          {"cde", s.cde},      {"nees", s.nees},       {"iou", s.iou}};
}

nlohmann::ordered_json CrispJson(const eval::CrispSummary& c) {
  return {{"objects", c.n},          {"crisp_raw", c.raw},        {"crisp_corrected", c.corrected},
          {"crisp_truth", c.truth},  {"crisp_track_aligned", c.track_aligned}, {"integrated_distance_error", c.distance_error}};
}

nlohmann::ordered_json TrackingJson(const eval::TrackingCounts& t) {
  return {{"gt_object_frames", t.gt_object_frames}, {"misses", t.misses},
          {"false_positives", t.false_positives}, {"id_switches", t.id_switches},
          {"mota", t.mota()}, {"near_moving_object_frames", t.near_moving},
          {"near_moving_found", t.near_moving_found}, {"recall", t.recall()},
          {"near_moving_claims", t.moving_claims}, {"near_false_moving_claims", t.moving_claims_false},
          {"near_false_moving_claims_fragments", t.moving_claims_fragment},
          {"false_moving_fraction", t.false_moving_fraction()}};
}

}  // namespace

nlohmann::ordered_json MetricsJson(const std::vector<RunEvaluation>& evals, const EvalOptions& o) {
  nlohmann::ordered_json j;
  std::map<std::string, std::vector<const RunEvaluation*>> by_method;
  for (const auto& e : evals) by_method[e.method].push_back(&e);
  for (const auto& [method, list] : by_method) {
    nlohmann::ordered_json m;
    std::vector<eval::ObjectFrameRecord> all;
    std::vector<eval::ObjectSummary> objs;
    eval::TrackingCounts tc;
    for (const RunEvaluation* e : list) {
      nlohmann::ordered_json sj;
      sj["all"] = SummaryJson(eval::Summarize(e->records));
      sj["cars_within_40m"] = SummaryJson(eval::Summarize(e->records, [&](const auto& r) { return r.cls == "car" && r.range_m <= o.near_range_m; }));
      sj["near_after_warmup"] = SummaryJson(eval::Summarize(e->records, [&](const auto& r) { return NearAfterWarmup(r, o); }));
      sj["objects"] = CrispJson(eval::SummarizeObjects(e->objects));
      sj["tracking"] = TrackingJson(e->tracking);
      sj["time_per_stage"] = e->timing;
      sj["ego"] = {{"source", e->ego_source}};
      if (e->ego_rpe)
        sj["ego"]["relative_pose_error_10m"] = {{"segments", e->ego_rpe->segments},
                                                {"translation_pct", e->ego_rpe->translation_pct},
                                                {"max_translation_pct", e->ego_rpe->max_translation_pct},
                                                {"rotation_deg_per_m", e->ego_rpe->rotation_deg_per_m}};
      m["scenarios"][e->scenario] = sj;
      all.insert(all.end(), e->records.begin(), e->records.end());
      objs.insert(objs.end(), e->objects.begin(), e->objects.end());
      tc += e->tracking;
    }
    m["total"]["all"] = SummaryJson(eval::Summarize(all));
    m["total"]["cars_within_40m"] = SummaryJson(eval::Summarize(all, [&](const auto& r) { return r.cls == "car" && r.range_m <= o.near_range_m; }));
    m["total"]["near_after_warmup"] = SummaryJson(eval::Summarize(all, [&](const auto& r) { return NearAfterWarmup(r, o); }));
    m["total"]["objects"] = CrispJson(eval::SummarizeObjects(objs));
    m["total"]["tracking"] = TrackingJson(tc);
    j[method] = m;
  }
  return j;
}

std::string RecordsCsv(const std::vector<RunEvaluation>& evals) {
  std::string s = "scenario,method,frame,gt_id,class,track_id,range_m,vx,vy,vz,gt_vx,gt_vy,gt_vz,err,err_radial,err_tangential,nees,iou,mpe,mpe_raw,cde,points,far_error,yaw_rate,gt_yaw_rate,cww,moving,track_age\n";
  for (const auto& e : evals)
    for (const auto& r : e.records)
      s += fmt::format("{},{},{},{},{},{},{:.3f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.3f},{:.3f},{:.4f},{:.4f},{:.4f},{},{:.4f},{:.5f},{:.5f},{:.6e},{:d},{}\n",
                       r.scenario, e.method, r.frame, r.gt_id, r.cls, r.track_id, r.range_m, r.v_est.x(), r.v_est.y(), r.v_est.z(),
                       r.v_gt.x(), r.v_gt.y(), r.v_gt.z(), r.error().norm(), r.radial_error(), r.tangential_error(), r.nees(),
                       r.iou, r.mpe, r.mpe_raw, r.cde, r.points, r.far_error, r.yaw_rate_est, r.yaw_rate_gt, r.yaw_rate_variance, r.moving_claim ? 1 : 0,
                       r.track_age);
  return s;
}

std::string MetricsTable(const std::vector<RunEvaluation>& evals, const EvalOptions& o) {
  std::string s = fmt::format("{:<22} {:<9} {:>5} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6} {:>5} {:>4}\n",
                              "scenario", "method", "n", "v_rmse", "v_med", "v_rad", "v_tan", "MPE_cm", "raw_cm",
                              "CDE_cm", "NEES", "c_raw", "c_cor", "c_tru", "dist%", "IoU", "IDSW");
  for (const auto& e : evals) {
    const auto sm = eval::Summarize(e.records);
    const auto c = eval::SummarizeObjects(e.objects);
    s += fmt::format("{:<22} {:<9} {:>5} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.3f} {:>8.2f} {:>8.2f} {:>7.2f} {:>6.2f} {:>6.3f} {:>6.3f} {:>6.3f} {:>6.2f} {:>5.2f} {:>4}\n",
                     e.scenario.substr(0, 22), e.method, sm.n, sm.v_rmse, sm.v_median, sm.v_rmse_radial, sm.v_rmse_tangential,
                     100 * sm.mpe, 100 * sm.mpe_raw, 100 * sm.cde, sm.nees, c.raw, c.corrected, c.truth,
                     100 * c.distance_error, sm.iou, e.tracking.id_switches);
  }
  return s;
}

std::string EgoTable(const std::vector<RunEvaluation>& evals) {
  std::string s = fmt::format("{:<22} {:<9} {:<9} {:>8} {:>8} {:>8} {:>9}\n", "scenario", "method", "ego", "segments",
                              "RPE_t%", "max_t%", "RPE_deg/m");
  for (const auto& e : evals) {
    if (!e.ego_rpe) continue;
    s += fmt::format("{:<22} {:<9} {:<9} {:>8} {:>8.3f} {:>8.3f} {:>9.4f}\n", e.scenario.substr(0, 22), e.method, e.ego_source,
                     e.ego_rpe->segments, e.ego_rpe->translation_pct, e.ego_rpe->max_translation_pct, e.ego_rpe->rotation_deg_per_m);
  }
  return s;
}

}  // namespace lidvel::io
