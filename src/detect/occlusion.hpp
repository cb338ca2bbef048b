#pragma once
// What something nearer hides (issue 18). A cluster's outline is the object's only where it ends
// against free space; where a nearer object hides the rest (a car seen over the roof of the car in
// front, a pedestrian behind a parked van), the outline is the occluder's shadow, and it moves
// with the occluder and the sensor, not with the object. A box placed by such a face
// (detect/best_view.hpp) drifts with the shadow: the tracker reads the drift as velocity.
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "geometry/box.hpp"
#include "geometry/detection.hpp"
#include "geometry/point_cloud.hpp"

namespace lidvel::detect {

struct OcclusionOptions {
  double cell_deg = 0.4;       // the bearing × elevation cells: about a Horizon frame's point spacing
  double range_gap_m = 0.5;    // an occluder: nearer than the cluster's return in a cell by more than this
  double min_fraction = 0.3;   // hidden: at least this share of the cells (a cluster's, a face's) beside an occluder
  // Each box's four upright faces tested (Detection::hidden_faces): the returns within
  // face_band_m of a face are its cells. A placement by the visible faces keeps a face nothing
  // hides (best_view.hpp).
  bool faces = true;
  double face_band_m = 0.3;
  // A face seen over something (a car's front over the roof of the car ahead of it) shows only its
  // top: a windscreen, a roof's end, not the bumper. A face whose returns within face_band_m all
  // lie higher above their ground than this share of the box's height is hidden too. (Against
  // the cluster's own lowest return instead, the faces of a car seen only over a roof are not
  // singled out: measured worse, docs/experiments.md.) 0: off.
  double face_min_low_share = 0.5;
  // A cluster hidden as a whole (min_fraction of its cells) boxed with its centre as uncertain
  // across as along. Off: it helped a track already established behind another car, and slowed
  // every young track's convergence (docs/experiments.md).
  bool widen_hidden = false;
};

// The frame's returns in bearing × elevation cells around the sensor, each cell's nearest and
// its nearest of another label. Labels: a cluster's (≥ 0), or −1 for a return in no cluster (an
// occluder all the same).
class OcclusionGrid {
 public:
  OcclusionGrid(const std::vector<Vec3>& points, const std::vector<int>& label, const Vec3& sensor,
                const OcclusionOptions& options);
  // The share of the cells of the returns `idx` (indices into the grid's points, all of label
  // `l`) beside something nearer: a return of another label in the cell or one of its eight
  // neighbours, nearer to the sensor than `idx`'s nearest in that cell by more than range_gap_m.
  double HiddenShare(const std::vector<size_t>& idx, int l) const;

 private:
  struct Cell {
    double r1, r2;   // the nearest return, and the nearest of another label than its (l1)
    int l1;
    void Add(double r, int l);
    double NearestNotOf(int l) const { return l1 != l ? r1 : r2; }
  };
  int64_t Key(int64_t b, int64_t e) const;
  OcclusionOptions options_;
  int64_t bearing_cells_ = 1;
  std::vector<int64_t> b_, e_;
  std::vector<double> r_;
  std::unordered_map<int64_t, Cell> cells_;
};

// For each cluster (label 0 … n_clusters − 1 of `points`), its OcclusionGrid::HiddenShare.
std::vector<double> OccludedClusters(const std::vector<Vec3>& points, const std::vector<int>& label, int n_clusters,
                                     const Vec3& sensor, const OcclusionOptions& options);

// Which faces of `box` (a cluster's footprint box) are hidden: the cells of the cluster's returns
// within options.face_band_m of a face, at least options.min_fraction of them beside an occluder,
// or all of them above their ground by options.face_min_low_share of the box's height.
// `pts` are the cluster's points the box was fitted to (deskewed or not), `idx` the same
// returns' indices into the grid, of label `l`; `heights` each point's height above its own
// ground (on a slope the uphill end's road is higher than the box's bottom), or empty: above the
// box's bottom.
HiddenFaces TestFaces(const OcclusionGrid& grid, const Box3& box, const std::vector<Vec3>& pts,
                      const std::vector<size_t>& idx, int l, const OcclusionOptions& options,
                      const std::vector<double>& heights = {});

}  // namespace lidvel::detect
