#pragma once
// The simulated world: the ground plane z = 0 and rigid bodies made of a few axis-aligned parts in
// their own frame (a car is wheels + body + cabin, not one box), some static, some moving.
// Ray casting against it gives lidar returns and camera pixels with occlusion.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "geometry/box.hpp"
#include "sim/motion.hpp"

namespace lidvel::sim {

struct Part {
  Vec3 center = Vec3::Zero();     // in the body frame (origin: bottom-face centre, x forward)
  Vec3 half = Vec3::Zero();       // half extents
  Vec3 color = Vec3(0.5, 0.5, 0.5);  // linear RGB in [0, 1]
  double reflectivity = 0.5;
  double texture_cell_m = 0.2;    // size of the texture's checker cells (corners for KLT)
};

struct Shape {
  std::vector<Part> parts;
  Vec3 size = Vec3::Zero();       // l w h of the whole shape's bounding box
};

// A shape of the given class filling the box of the given size; color_seed varies the paint.
Shape MakeShape(const std::string& cls, const Vec3& size, uint64_t color_seed);

struct Body {
  int label = 0;                  // object id, 0 for static
  std::string cls;
  Shape shape;
  std::optional<Motion> motion;   // none: static at `pose`
  Iso3 pose = Iso3::Identity();
  uint64_t texture_seed = 0;

  Iso3 PoseAt(double t) const { return motion ? Evaluate(*motion, t).T() : pose; }
};

struct Hit {
  double range = 0;               // distance along the (unit) ray
  int label = 0;                  // 0 = ground or static
  int body = -1;                  // index into World::bodies, -1 for the ground
  Vec3 normal_world = Vec3::UnitZ();
  double reflectivity = 0.3;
  Vec3 albedo = Vec3::Constant(0.5);  // texture-modulated colour at the hit
};

// Body poses at one instant, so that a ray cast at that instant transforms once per body.
struct Snapshot {
  std::vector<Iso3> T_world_body;
  std::vector<Iso3> T_body_world;
};

class World {
 public:
  std::vector<Body> bodies;
  Terrain terrain;
  Vec3 sky_color = Vec3(0.62, 0.74, 0.90);

  Snapshot At(double t) const;
  // Nearest hit of the ray origin + s dir (|dir| = 1), s in (0, max_range]; `candidates` limits
  // the bodies tested (empty: all).
  // Distance from a world point to the surface of body `body` (-1: the ground plane) at the
  // snapshot's instant — the truth the simulator's returns are checked against.
  double SurfaceDistance(const Snapshot& snap, int body, const Vec3& p_world) const;
  std::optional<Hit> Cast(const Snapshot& snap, const Vec3& origin, const Vec3& dir, double max_range,
                          const std::vector<int>* candidates = nullptr, bool shade = false) const;
};

}  // namespace lidvel::sim
