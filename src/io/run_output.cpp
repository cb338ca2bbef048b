#include "io/run_output.hpp"

#include <cmath>
#include <fmt/format.h>

#include "common/error.hpp"
#include "io/csv.hpp"
#include "io/dataset.hpp"
#include "io/frame_source.hpp"
#include "io/pcd.hpp"

namespace lidvel::io {

std::string AbsoluteTimeText(int64_t origin_ns, double t_rel_s) {
  const int64_t ns = origin_ns + static_cast<int64_t>(std::llround(t_rel_s * 1e9));
  const int64_t s = ns >= 0 ? ns / 1000000000 : -((-ns + 999999999) / 1000000000);
  return fmt::format("{}.{:09d}", s, ns - s * 1000000000);
}

std::string TracksCsvHeader() {
  return "frame,t,track_id,class,x,y,z,yaw,l,w,h,vx,vy,vz,cxx,cxy,cxz,cyy,cyz,czz,"
         "refit_x,refit_y,refit_z,refit_l,refit_w,refit_h,corrected,yaw_rate,cww\n";
}

std::string TracksCsvRows(const pipeline::FrameResult& r, int64_t origin_ns) {
  std::string s;
  const std::string t_text = origin_ns != 0 ? AbsoluteTimeText(origin_ns, r.t_ref) : fmt::format("{:.9f}", r.t_ref);
  for (const auto& t : r.tracks) {
    const Vec3& p = t.box.bottom_center;
    const Mat3& C = t.velocity_covariance;
    const Vec3& q = t.refit.bottom_center;
    s += fmt::format(
        "{},{},{},{},{:.4f},{:.4f},{:.4f},{:.6f},{:.3f},{:.3f},{:.3f},{:.5f},{:.5f},{:.5f},{:.6e},{:.6e},{:.6e},{:.6e},"
        "{:.6e},{:.6e},{:.4f},{:.4f},{:.4f},{:.3f},{:.3f},{:.3f},{},{:.5f},{:.6e}\n",
        r.frame, t_text, t.track_id, t.cls, p.x(), p.y(), p.z(), t.box.yaw, t.box.l, t.box.w, t.box.h, t.velocity.x(),
        t.velocity.y(), t.velocity.z(), C(0, 0), C(0, 1), C(0, 2), C(1, 1), C(1, 2), C(2, 2), q.x(), q.y(), q.z(), t.refit.l,
        t.refit.w, t.refit.h, t.corrected ? 1 : 0, t.yaw_rate, t.yaw_rate_variance);
  }
  return s;
}

std::vector<TrackRow> ReadTracksCsv(const std::string& path) {
  CsvReader csv(path, {"frame", "t", "track_id", "class", "x", "y", "z", "yaw", "l", "w", "h", "vx", "vy", "vz", "cxx",
                       "cxy", "cxz", "cyy", "cyz", "czz"});
  std::vector<TrackRow> out;
  while (csv.Next()) {
    TrackRow r;
    r.frame = static_cast<int>(csv.Integer("frame"));
    r.t = csv.Number("t");
    r.track_id = static_cast<int>(csv.Integer("track_id"));
    r.cls = csv.Text("class");
    r.box = ReadBoxColumns(csv);
    r.velocity = Vec3(csv.Number("vx"), csv.Number("vy"), csv.Number("vz"));
    r.covariance << csv.Number("cxx"), csv.Number("cxy"), csv.Number("cxz"), csv.Number("cxy"), csv.Number("cyy"),
        csv.Number("cyz"), csv.Number("cxz"), csv.Number("cyz"), csv.Number("czz");
    r.refit = r.box;
    try {
      r.refit.bottom_center = Vec3(csv.Number("refit_x"), csv.Number("refit_y"), csv.Number("refit_z"));
      r.refit.l = csv.Number("refit_l");
      r.refit.w = csv.Number("refit_w");
      r.refit.h = csv.Number("refit_h");
      r.corrected = csv.Integer("corrected") != 0;
    } catch (const InputError&) {
      // Files of other tools without lidvel's extra columns.
      r.corrected = r.velocity.head<2>().norm() > 0;
    }
    if (csv.Has("yaw_rate") && csv.Has("cww")) {
      r.yaw_rate = csv.Number("yaw_rate");
      r.yaw_rate_variance = csv.Number("cww");
    }
    out.push_back(r);
  }
  return out;
}

void WriteCorrectedCloud(const std::string& path, const pipeline::FrameResult& r, const std::vector<uint32_t>& input_index) {
  const PointCloud& c = r.corrected_world;
  std::vector<PcdColumn> cols = PointColumns(c);
  PcdColumn index{"index", PcdType::kUint32, std::vector<double>(c.size())};
  PcdColumn track{"track", PcdType::kInt32, std::vector<double>(c.size())};
  for (size_t i = 0; i < c.size(); ++i) {
    index.values[i] = static_cast<double>(input_index.empty() ? i : input_index[i]);
    track.values[i] = r.point_track[i];
  }
  cols.push_back(std::move(index));
  cols.push_back(std::move(track));
  WritePcd(path, cols);
}

CorrectedCloud ReadCorrectedCloud(const std::string& path) {
  const auto cols = ReadPcd(path);
  const PcdColumn* x = FindColumn(cols, "x");
  const PcdColumn* y = FindColumn(cols, "y");
  const PcdColumn* z = FindColumn(cols, "z");
  const PcdColumn* idx = FindColumn(cols, "index");
  const PcdColumn* trk = FindColumn(cols, "track");
  for (auto [c, n] : {std::pair{x, "x"}, {y, "y"}, {z, "z"}, {idx, "index"}, {trk, "track"}})
    if (!c) throw InputError(path, "", n, "missing PCD field");
  CorrectedCloud out;
  for (size_t i = 0; i < x->values.size(); ++i) {
    out.xyz.emplace_back(x->values[i], y->values[i], z->values[i]);
    out.index.push_back(static_cast<uint32_t>(idx->values[i]));
    out.track.push_back(static_cast<int32_t>(trk->values[i]));
  }
  return out;
}

}  // namespace lidvel::io
