#include "sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/rng.hpp"

namespace lidvel::sim {

namespace {

Part MakePart(double x0, double x1, double y0, double y1, double z0, double z1, const Vec3& color,
              double reflectivity, double cell) {
  Part p;
  p.center = Vec3(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1));
  p.half = Vec3(0.5 * (x1 - x0), 0.5 * (y1 - y0), 0.5 * (z1 - z0));
  p.color = color;
  p.reflectivity = reflectivity;
  p.texture_cell_m = cell;
  return p;
}

Vec3 Paint(uint64_t seed) {
  const CounterRng rng(seed, 11);
  return Vec3(rng.Uniform(0, 0, 0.15, 0.95), rng.Uniform(0, 1, 0.15, 0.95), rng.Uniform(0, 2, 0.15, 0.95));
}

void AddWheels(Shape& s, double l, double w, double d, double axle_x) {
  const Vec3 tyre(0.08, 0.08, 0.08);
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0}) {
      const double cx = sx * axle_x, cy = sy * (0.5 * w - 0.13);
      s.parts.push_back(MakePart(cx - 0.5 * d, cx + 0.5 * d, cy - 0.12, cy + 0.12, 0, d, tyre, 0.1, 0.15));
    }
}

}  // namespace

Shape MakeShape(const std::string& cls, const Vec3& size, uint64_t color_seed) {
  const double l = size.x(), w = size.y(), h = size.z();
  const Vec3 paint = Paint(color_seed), glass(0.12, 0.14, 0.18), skin(0.8, 0.62, 0.5);
  Shape s;
  s.size = size;
  if (cls == "car") {
    const double d = std::min(0.65, 0.42 * h);
    AddWheels(s, l, w, d, 0.32 * l);
    s.parts.push_back(MakePart(-0.5 * l, 0.5 * l, -0.5 * w, 0.5 * w, 0.55 * d, 0.62 * h, paint, 0.6, 0.25));
    s.parts.push_back(MakePart(-0.38 * l, 0.16 * l, -0.44 * w, 0.44 * w, 0.62 * h, h, glass, 0.25, 0.2));
  } else if (cls == "truck") {
    const double d = std::min(1.0, 0.3 * h);
    AddWheels(s, l, w, d, 0.36 * l);
    s.parts.push_back(MakePart(-0.5 * l, 0.3 * l, -0.5 * w, 0.5 * w, 0.6 * d, h, paint, 0.6, 0.4));
    s.parts.push_back(MakePart(0.32 * l, 0.5 * l, -0.47 * w, 0.47 * w, 0.6 * d, 0.8 * h, Paint(color_seed + 1), 0.5, 0.3));
  } else if (cls == "cyclist") {
    s.parts.push_back(MakePart(-0.5 * l, 0.5 * l, -0.06, 0.06, 0.0, 0.55 * h, Vec3(0.1, 0.1, 0.1), 0.3, 0.15));
    s.parts.push_back(MakePart(-0.2 * l, 0.1 * l, -0.5 * w, 0.5 * w, 0.5 * h, 0.86 * h, paint, 0.5, 0.12));
    s.parts.push_back(MakePart(-0.12 * l, 0.02 * l, -0.2 * w, 0.2 * w, 0.86 * h, h, skin, 0.4, 0.1));
  } else {  // pedestrian: two legs, torso, head
    s.parts.push_back(MakePart(-0.2 * l, 0.2 * l, -0.45 * w, -0.05 * w, 0, 0.48 * h, Vec3(0.15, 0.2, 0.4), 0.4, 0.12));
    s.parts.push_back(MakePart(-0.2 * l, 0.2 * l, 0.05 * w, 0.45 * w, 0, 0.48 * h, Vec3(0.15, 0.2, 0.4), 0.4, 0.12));
    s.parts.push_back(MakePart(-0.3 * l, 0.3 * l, -0.5 * w, 0.5 * w, 0.48 * h, 0.86 * h, paint, 0.5, 0.12));
    s.parts.push_back(MakePart(-0.18 * l, 0.18 * l, -0.18 * w, 0.18 * w, 0.87 * h, h, skin, 0.4, 0.1));
  }
  return s;
}

Snapshot World::At(double t) const {
  Snapshot s;
  s.T_world_body.reserve(bodies.size());
  s.T_body_world.reserve(bodies.size());
  for (const Body& b : bodies) {
    s.T_world_body.push_back(b.PoseAt(t));
    s.T_body_world.push_back(s.T_world_body.back().inverse());
  }
  return s;
}

namespace {

// Slab test of a ray against an axis-aligned part; returns the entry distance and the entry face.
bool SlabHit(const Part& p, const Vec3& o, const Vec3& d, double& s_hit, int& axis, double& sign) {
  double s0 = 0.0, s1 = std::numeric_limits<double>::infinity();
  int ax = -1;
  double sg = 0;
  for (int k = 0; k < 3; ++k) {
    const double lo = p.center[k] - p.half[k], hi = p.center[k] + p.half[k];
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < lo || o[k] > hi) return false;
      continue;
    }
    double a = (lo - o[k]) / d[k], b = (hi - o[k]) / d[k];
    double face_sign = -1.0;          // entering through the low face
    if (a > b) { std::swap(a, b); face_sign = 1.0; }
    if (a > s0) { s0 = a; ax = k; sg = face_sign; }
    s1 = std::min(s1, b);
    if (s0 > s1) return false;
  }
  if (ax < 0) return false;           // origin inside the part
  s_hit = s0;
  axis = ax;
  sign = sg;
  return true;
}

// Checker cells with a random brightness each: strong, non-repeating corners for Shi–Tomasi.
double Texture(uint64_t seed, double u, double v, double cell) {
  const int64_t cu = static_cast<int64_t>(std::floor(u / cell));
  const int64_t cv = static_cast<int64_t>(std::floor(v / cell));
  const CounterRng rng(seed, 17);
  return rng.Uniform(static_cast<uint64_t>(cu * 73856093) ^ static_cast<uint64_t>(cv * 19349663), 0, 0.35, 1.0);
}

}  // namespace

double Terrain::HeightAt(double y) const {
  if (y > kerb_y_m[0] && y < kerb_y_m[1]) return 0.0;
  const double beyond = y >= kerb_y_m[1] ? y - slope_y_m[1] : slope_y_m[0] - y;
  return kerb_height_m + slope_grade * std::max(0.0, beyond);
}

namespace {

// The ray's first hit of the terrain: its planar pieces z = a + b y over y in [lo, hi], hit
// from above, and the kerbs' faces, vertical at y = kerb_y_m[k] from 0 to the kerb height.
std::optional<Hit> CastTerrain(const Terrain& g, const Vec3& o, const Vec3& d, double max_range) {
  struct Piece { double lo, hi, a, b; };
  const double h = g.kerb_height_m, s0 = g.slope_y_m[0], s1 = g.slope_y_m[1], k0 = g.kerb_y_m[0], k1 = g.kerb_y_m[1];
  const Piece pieces[5] = {{-Terrain::kNone * 10, s0, h + g.slope_grade * s0, -g.slope_grade}, {s0, k0, h, 0}, {k0, k1, 0, 0},
                           {k1, s1, h, 0}, {s1, Terrain::kNone * 10, h - g.slope_grade * s1, g.slope_grade}};
  std::optional<Hit> best;
  double best_s = max_range;
  for (const Piece& p : pieces) {
    const double den = d.z() - p.b * d.y();
    if (p.hi <= p.lo || den > -1e-12) continue;   // empty, or the ray does not descend onto it
    const double s = (p.a + p.b * o.y() - o.z()) / den, y = o.y() + s * d.y();
    if (s <= 0 || s >= best_s || y < p.lo || y > p.hi) continue;
    best_s = s;
    best = Hit{};
    best->range = s;
    best->normal_world = Vec3(0, -p.b, 1).normalized();
  }
  for (double k : {k0, k1}) {
    if (std::abs(d.y()) < 1e-12 || h <= 0) continue;
    const double s = (k - o.y()) / d.y(), z = o.z() + s * d.z();
    if (s <= 0 || s >= best_s || z < 0 || z > h) continue;
    best_s = s;
    best = Hit{};
    best->range = s;
    best->normal_world = Vec3(0, d.y() > 0 ? -1 : 1, 0);
  }
  return best;
}

}  // namespace

double World::SurfaceDistance(const Snapshot& snap, int body, const Vec3& p_world) const {
  if (body < 0) {
    double dist = std::abs(p_world.z() - terrain.HeightAt(p_world.y()));
    if (p_world.z() >= 0 && p_world.z() <= terrain.kerb_height_m)
      for (double k : terrain.kerb_y_m) dist = std::min(dist, std::abs(p_world.y() - k));
    return dist;
  }
  const Vec3 q = snap.T_body_world[body] * p_world;
  double best = std::numeric_limits<double>::infinity();
  for (const Part& part : bodies[body].shape.parts) {
    const Vec3 d = (q - part.center).cwiseAbs() - part.half;
    // Outside: Euclidean distance to the box; inside: distance to the nearest face.
    const double dist = d.maxCoeff() > 0 ? d.cwiseMax(0.0).norm() : -d.maxCoeff();
    best = std::min(best, dist);
  }
  return best;
}

std::optional<Hit> World::Cast(const Snapshot& snap, const Vec3& origin, const Vec3& dir, double max_range,
                               const std::vector<int>* candidates, bool shade) const {
  std::optional<Hit> best;
  double best_s = max_range;
  // The ground: the plane z = 0 hit from above only, or the terrain's kerbs and slopes.
  std::optional<Hit> ground;
  if (!terrain.flat()) {
    ground = CastTerrain(terrain, origin, dir, best_s);
  } else if (dir.z() < -1e-9 && origin.z() > 0 && -origin.z() / dir.z() < best_s) {
    ground = Hit{};
    ground->range = -origin.z() / dir.z();
  }
  if (ground) {
    best_s = ground->range;
    ground->reflectivity = 0.25;
    if (shade) {
      const Vec3 p = origin + best_s * dir;
      ground->albedo = Vec3(0.45, 0.45, 0.47) * (0.6 + 0.5 * Texture(7, p.x(), p.y(), 0.7));
    }
    best = ground;
  }
  const size_t n = candidates ? candidates->size() : bodies.size();
  for (size_t ci = 0; ci < n; ++ci) {
    const int bi = candidates ? (*candidates)[ci] : static_cast<int>(ci);
    const Body& body = bodies[bi];
    const Iso3& T_bw = snap.T_body_world[bi];
    const Vec3 o = T_bw * origin;
    const Vec3 d = T_bw.linear() * dir;
    // Bounding-sphere reject before the per-part slab tests.
    const Vec3 c(0, 0, 0.5 * body.shape.size.z());
    const double r = 0.5 * body.shape.size.norm();
    const Vec3 oc = o - c;
    const double bproj = oc.dot(d);
    if (oc.squaredNorm() - bproj * bproj > r * r) continue;
    if (bproj > 0 && oc.norm() > r) continue;
    for (size_t pi = 0; pi < body.shape.parts.size(); ++pi) {
      const Part& part = body.shape.parts[pi];
      double s;
      int axis;
      double sign;
      if (!SlabHit(part, o, d, s, axis, sign) || s >= best_s || s <= 0) continue;
      best_s = s;
      Hit h;
      h.range = s;
      h.label = body.label;
      h.body = bi;
      Vec3 n_local = Vec3::Zero();
      n_local[axis] = sign;
      h.normal_world = snap.T_world_body[bi].linear() * n_local;
      h.reflectivity = part.reflectivity;
      if (shade) {
        const Vec3 q = o + s * d;
        const int ua = (axis + 1) % 3, va = (axis + 2) % 3;
        const uint64_t seed = body.texture_seed * 131 + pi * 7 + axis * 2 + (sign > 0);
        h.albedo = part.color * Texture(seed, q[ua], q[va], part.texture_cell_m);
      }
      best = h;
    }
  }
  return best;
}

}  // namespace lidvel::sim
