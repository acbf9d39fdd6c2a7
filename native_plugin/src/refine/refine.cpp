// Depth refinement, held step by step to python/vrprop/track/refine.py (the reference): the same
// depth points, pairing, costs, Levenberg-Marquardt steps, flip search and tie rule. What differs
// is how each depth point finds its nearest camera-facing sample of its own section, where the
// reference spends its time (a k-d tree built per section per evaluation). Here the search runs
// in the prop's model frame, against k-d trees built once for a rigid prop (per weight vector,
// reused while the weights move little, for a blend-shape one), and each depth point remembers
// its last answer and the samples nearest it when it was last searched, with bounds under how
// near any other sample can be: most evaluations are answered from those, exactly as the search
// would answer.
#include "refine/refine.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>
#include <tuple>
#include <utility>

#include <Eigen/Dense>

#include "core/errors.hpp"
#include "region/region.hpp"

namespace vrp {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The reference's constants.
constexpr double kTukeyC = 4.685;         // Tukey's biweight: 95 % efficiency under Gaussian noise
constexpr double kMadToSigma = 1.4826;    // median absolute deviation -> standard deviation (Gaussian)
constexpr double kRidge = 1e-12;          // keeps the damped system solvable along unseen directions
constexpr double kDampingFloor = 1e-7;    // the damping stops shrinking here (steps stay near Gauss-Newton)
constexpr double kDampingCeiling = 1e4;   // damped this hard, no step lowers the cost: the fit has converged
constexpr double kDampingShrink = 3;      // after a step that lowered the cost
constexpr double kDampingGrow = 4;        // after a step that did not
constexpr double kSmallRotation = 1e-4;   // rad: with kSmallTranslation (m), a step this small ends a fit
constexpr double kSmallTranslation = 1e-5;
constexpr float kNormalFloor = 1e-12f;    // a degenerate face keeps a zero normal (faces nothing), not NaN
constexpr double kTieWeights = 0.1;       // and whose weights are at most this far apart (a deep fold read as shallow: 0.7)
constexpr double kScipySmallAngle = 1e-3; // rad: scipy's from_rotvec uses the Taylor series below this

// Nearest-neighbour bookkeeping (native only; it never changes which sample a point is paired with).
constexpr int kLeafSize = 8;              // samples per k-d tree leaf: a few distance tests beat deeper descents
constexpr int kCandidates = 1;           // samples remembered per depth point between evaluations: the bench's
                                          // pizza refined in 18.0 ms with 12, 13.8 with 4, 12.2 with 1 (the search
                                          // for a longer list costs more than the searches it saves)
constexpr int kMaxTreeDepth = 64;         // median splits keep depth ~log2(samples / leaf): far below this
constexpr double kWeightSkin = 0.02;      // candidates stay valid while the weights move this little (|dw|;
                                          // 0.05 and 0.1: slower, more of the tree is searched for each list)
constexpr double kTreeDrift = 0.1;        // trees are rebuilt when the weights moved further (|dw|)
constexpr size_t kShapeCache = 4;         // blend-shape props: sample layouts kept per weight vector
constexpr size_t kTreeCache = 3;          // ... and tree sets (the fit's, the start's and a spare)

// ---------------------------------------------------------------------------------------------
// Small geometry.

// scipy's Rotation.from_rotvec(v).as_matrix(), through the same quaternion.
Matrix3d rotation_from_vector(const Vector3d& v) {
  const double angle = v.norm();
  const double angle2 = angle * angle;
  const double scale = angle <= kScipySmallAngle ? 0.5 - angle2 / 48 + angle2 * angle2 / 3840 : std::sin(angle / 2) / angle;
  const double x = scale * v.x(), y = scale * v.y(), z = scale * v.z(), w = std::cos(angle / 2);
  const double x2 = x * x, y2 = y * y, z2 = z * z, w2 = w * w;
  const double xy = x * y, zw = z * w, xz = x * z, yw = y * w, yz = y * z, xw = x * w;
  Matrix3d R;
  R << x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw),  //
      2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw),  //
      2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2;
  return R;
}

// The reference's flip candidates: +90, 180 and -90 degrees about the prop's x, y and z axes.
std::array<Matrix3d, 9> quarter_and_half_turns() {
  std::array<Matrix3d, 9> turns;
  const std::array<double, 3> degrees = {90, 180, -90};
  for (int axis = 0; axis < 3; ++axis)
    for (int a = 0; a < 3; ++a)
      turns[3 * axis + a] = rotation_from_vector(Vector3d::Unit(axis) * (degrees[a] * (kPi / 180.0)));  // np.radians
  return turns;
}

bool all_finite(const Matrix3d& R, const Vector3d& t, const std::vector<float>& w) {
  return R.allFinite() && t.allFinite() && std::all_of(w.begin(), w.end(), [](float x) { return std::isfinite(x); });
}

// numpy's linspace(0, n - 1, m).round(): m indices spread evenly over n, first and last included.
std::vector<size_t> pick_evenly(size_t n, size_t m) {
  std::vector<size_t> pick(m, 0);
  if (m < 2) return pick;
  const double step = static_cast<double>(n - 1) / static_cast<double>(m - 1);
  for (size_t i = 0; i < m; ++i) pick[i] = static_cast<size_t>(std::nearbyint(static_cast<double>(i) * step));
  pick[m - 1] = n - 1;  // numpy sets the end point exactly
  return pick;
}

// ---------------------------------------------------------------------------------------------
// Depth points.

struct DepthPoints {
  std::vector<Vector3d> q;     // camera frame, metres
  std::vector<int> section;
  size_t size() const { return q.size(); }
};

// Depth as the reference sees it: non-finite values count as no depth (0).
float usable_depth(float d) { return std::isfinite(d) ? d : 0.0f; }

// python: segmenter.depth_edges at one pixel with depth: the 3x3 dilation of depth minus the 3x3
// erosion of depth-with-no-depth-as-infinity (neighbours outside the image ignored, as OpenCV's
// default border), compared in float32 as numpy does.
bool on_depth_edge(const cv::Mat& depth, int v, int u, float jump) {
  float highest = -std::numeric_limits<float>::infinity();
  float nearest = std::numeric_limits<float>::infinity();
  for (int y = std::max(v - 1, 0); y <= std::min(v + 1, depth.rows - 1); ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = std::max(u - 1, 0); x <= std::min(u + 1, depth.cols - 1); ++x) {
      const float d = usable_depth(row[x]);
      highest = std::max(highest, d);
      if (d > 0) nearest = std::min(nearest, d);
    }
  }
  return highest - nearest > jump;
}

// python: refine.depth_points. Pixels in np.nonzero's row-major order.
DepthPoints depth_points(const cv::Mat& sections, const cv::Mat& depth, const Intrinsics& k, const RefineOptions& o) {
  if (sections.type() != CV_8UC1 || depth.type() != CV_32FC1 || sections.size() != depth.size())
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: sections must be CV_8U and depth CV_32F of one size");
  const float jump = static_cast<float>(o.edge_jump);
  std::vector<std::pair<int, int>> pixels;
  for (int v = 0; v < sections.rows; ++v) {
    const uint8_t* label = sections.ptr<uint8_t>(v);
    const float* row = depth.ptr<float>(v);
    for (int u = 0; u < sections.cols; ++u) {
      if (u + kBackgroundRun <= sections.cols && all_background(label + u)) {
        u += kBackgroundRun - 1;
        continue;
      }
      if (label[u] != kBackground && usable_depth(row[u]) > 0 && !on_depth_edge(depth, v, u, jump)) pixels.emplace_back(v, u);
    }
  }
  std::vector<size_t> pick;
  if (pixels.size() > static_cast<size_t>(std::max(o.max_points, 0))) {
    pick = pick_evenly(pixels.size(), static_cast<size_t>(o.max_points));
  } else {
    pick.resize(pixels.size());
    std::iota(pick.begin(), pick.end(), size_t{0});
  }
  DepthPoints out;
  out.q.reserve(pick.size());
  out.section.reserve(pick.size());
  for (const size_t p : pick) {
    const auto [v, u] = pixels[p];
    const double z = depth.at<float>(v, u);
    out.q.emplace_back((u - k.cx) / k.fx * z, (v - k.cy) / k.fy * z, z);
    out.section.push_back(sections.at<uint8_t>(v, u));
  }
  return out;
}

DepthPoints subset(const DepthPoints& all, size_t count) {
  DepthPoints out;
  for (const size_t p : pick_evenly(all.size(), std::min(count, all.size()))) {
    out.q.push_back(all.q[p]);
    out.section.push_back(all.section[p]);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Surface samples: p_j(w) = base_j + sum_k w_k blend[k]_j (python: SurfaceSamples).

struct SampleTable {
  std::vector<int> section;                 // of each sample
  std::vector<int> used_face;               // each sample's face, as an index into faces
  std::vector<int> faces;                   // the faces that carry samples
  std::vector<Vector3d> base;
  std::vector<std::vector<Vector3d>> blend;
  std::vector<double> reach;                // of each sample: |p(w) - p(w')| <= reach |w - w'| (Cauchy-Schwarz)
  std::vector<std::vector<int>> by_section; // sample indices of each section
  size_t size() const { return base.size(); }
};

SampleTable make_sample_table(const PropModel& model, const SurfaceSamples& samples) {
  const auto V = model.vertices.rows(), F = model.faces.rows();
  if (samples.face.size() != samples.bary.size())
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: surface samples need one barycentric triple per face index");
  if (static_cast<Eigen::Index>(model.vertex_sections.size()) != V)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: the model needs one section per vertex");
  SampleTable table;
  const size_t S = samples.face.size(), n = model.blend_shapes.size();
  table.blend.assign(n, std::vector<Vector3d>(S));
  std::vector<int> face_slot(static_cast<size_t>(F), -1);
  for (size_t j = 0; j < S; ++j) {
    const int f = samples.face[j];
    if (f < 0 || f >= F) throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: a surface sample's face is out of range");
    if (face_slot[f] < 0) {
      face_slot[f] = static_cast<int>(table.faces.size());
      table.faces.push_back(f);
    }
    table.used_face.push_back(face_slot[f]);
    const Eigen::Vector3d& b = samples.bary[j];
    const auto corner = [&](int c) { return model.faces(f, c); };
    // (bary * corners).sum(): ((b0 v0 + b1 v1) + b2 v2), as numpy adds them
    const auto mix = [&](const Vertices& v) -> Vector3d {
      return (b[0] * v.row(corner(0)) + b[1] * v.row(corner(1))).transpose() + b[2] * v.row(corner(2)).transpose();
    };
    table.base.push_back(mix(model.vertices));
    double reach2 = 0;
    for (size_t k = 0; k < n; ++k) {
      table.blend[k][j] = mix(model.blend_shapes[k]);
      reach2 += table.blend[k][j].squaredNorm();
    }
    table.reach.push_back(std::sqrt(reach2));
    const int s = model.vertex_sections[corner(0)];
    if (s < 0) throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: a vertex has a negative section");
    table.section.push_back(s);
    if (static_cast<size_t>(s) >= table.by_section.size()) table.by_section.resize(s + 1);
    table.by_section[s].push_back(static_cast<int>(j));
  }
  return table;
}

// The samples for one weight vector, in the model frame.
struct Shape {
  std::vector<double> weights;
  std::vector<Vector3d> point;
  std::vector<Vector3d> normal;  // unit outward normal of each sample's face (float32, as the reference)
  uint64_t used = 0;             // for the cache: when it was last asked for
};

// A sample faces the camera when (R n) . (R p + t) < 0, i.e. n . (p + R^T t) < 0 in the model frame.
bool faces_camera(const Shape& shape, int j, const Vector3d& camera_offset) {
  return shape.normal[j].dot(shape.point[j] + camera_offset) < 0;
}

// The mesh in float32, as the reference's PropModel holds it (its normals are computed in float32).
using Vertices32 = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
struct Mesh32 {
  Vertices32 vertices;
  std::vector<Vertices32> blend;
  Faces faces;
};

Mesh32 mesh32(const PropModel& model) {
  Mesh32 mesh{model.vertices.cast<float>(), {}, model.faces};
  for (const Vertices& b : model.blend_shapes) mesh.blend.push_back(b.cast<float>());
  return mesh;
}

// Unit outward normals of `faces` for weights w (python: SurfaceSamples.normals of
// model.deformed(w), both in float32).
std::vector<Eigen::Vector3f> face_normals(const Mesh32& mesh, const std::vector<int>& faces, const std::vector<double>& w) {
  Vertices32 deformed = mesh.vertices;
  if (!w.empty()) {  // V + sum_k w_k B_k, the offsets summed first as numpy's tensordot
    Vertices32 offset = static_cast<float>(w[0]) * mesh.blend[0];
    for (size_t k = 1; k < w.size(); ++k) offset += static_cast<float>(w[k]) * mesh.blend[k];
    deformed += offset;
  }
  std::vector<Eigen::Vector3f> normals;
  normals.reserve(faces.size());
  for (const int f : faces) {
    const Eigen::Vector3f v0 = deformed.row(mesh.faces(f, 0));
    const Eigen::Vector3f a = deformed.row(mesh.faces(f, 1)).transpose() - v0;
    const Eigen::Vector3f b = deformed.row(mesh.faces(f, 2)).transpose() - v0;
    const Eigen::Vector3f c(a.y() * b.z() - a.z() * b.y(), a.z() * b.x() - a.x() * b.z(), a.x() * b.y() - a.y() * b.x());
    const float length = std::sqrt(c.x() * c.x() + c.y() * c.y() + c.z() * c.z());
    normals.push_back(c / std::max(length, kNormalFloor));
  }
  return normals;
}

void lay_out(Shape& shape, const Mesh32& mesh, const SampleTable& table, const std::vector<double>& w) {
  shape.weights = w;
  shape.point.resize(table.size());
  static_assert(sizeof(Vector3d) == 3 * sizeof(double), "sample arrays are read as flat arrays of doubles");
  const auto flat = [](const std::vector<Vector3d>& v) { return Eigen::Map<const VectorXd>(v.front().data(), 3 * static_cast<Eigen::Index>(v.size())); };
  if (table.size() == 0) return;
  Eigen::Map<VectorXd> point(shape.point.front().data(), 3 * static_cast<Eigen::Index>(table.size()));
  if (w.empty()) {
    point = flat(table.base);
  } else {  // P0 + sum_k w_k PB_k, the offsets summed first as numpy's tensordot
    point = w[0] * flat(table.blend[0]);
    for (size_t k = 1; k < w.size(); ++k) point += w[k] * flat(table.blend[k]);
    point += flat(table.base);
  }
  const std::vector<Eigen::Vector3f> normals = face_normals(mesh, table.faces, w);
  shape.normal.resize(table.size());
  for (size_t j = 0; j < table.size(); ++j) shape.normal[j] = normals[table.used_face[j]].cast<double>();
}

// ---------------------------------------------------------------------------------------------
// Nearest samples.

// A k-d tree over some samples, each node with the bounding box of its samples as they lay when it
// was built and their largest reach. Searched with the samples where they lie now and `drift`, how
// far the weights moved since the build, so that its pruning stays exact.
class SampleTree {
 public:
  SampleTree(std::vector<int> samples, const std::vector<Vector3d>& point, const std::vector<double>& reach)
      : order_(std::move(samples)) {
    if (!order_.empty()) build(0, static_cast<int>(order_.size()), point, reach, 0);
  }

  // Offers visit(j, squared distance) the samples of the nodes that visit.enter(node, lower2,
  // reach) accepts, nearer nodes first; lower2 is a squared lower bound on the distance from y of
  // the node's samples now.
  template <class Visitor>
  void search(const Vector3d& y, const std::vector<Vector3d>& point, double drift, Visitor& visit) const {
    if (nodes_.empty()) return;
    struct Pending {
      int node;
      double lower2;
    };
    std::array<Pending, kMaxTreeDepth + 2> pending;  // left uninitialised: a search is short
    int top = 0;
    pending[top++] = {0, lower_distance2(nodes_[0], y, drift)};
    while (top > 0) {
      const Pending next = pending[--top];
      const Node& node = nodes_[next.node];
      if (!visit.enter(next.node, next.lower2, node.reach)) continue;
      if (node.left < 0) {
        for (int k = node.first; k < node.last; ++k) visit(order_[k], (point[order_[k]] - y).squaredNorm());
        continue;
      }
      const double left2 = lower_distance2(nodes_[node.left], y, drift);
      const double right2 = lower_distance2(nodes_[node.right], y, drift);
      const bool left_first = left2 <= right2;  // the nearer child first: it tightens the bounds soonest
      pending[top++] = left_first ? Pending{node.right, right2} : Pending{node.left, left2};
      pending[top++] = left_first ? Pending{node.left, left2} : Pending{node.right, right2};
    }
  }

  // marks[node] = whether any of the node's samples passes `test`.
  template <class Test>
  void mark(const Test& test, std::vector<uint8_t>& marks) const {
    marks.assign(nodes_.size(), 0);
    for (size_t index = nodes_.size(); index-- > 0;) {  // children come after their parent
      const Node& node = nodes_[index];
      if (node.left >= 0) {
        marks[index] = marks[node.left] | marks[node.right];
        continue;
      }
      for (int k = node.first; k < node.last && !marks[index]; ++k) marks[index] = test(order_[k]);
    }
  }

 private:
  struct Node {
    Vector3d lo, hi;
    double reach;
    int first, last;
    int left = -1, right = -1;
  };

  int build(int first, int last, const std::vector<Vector3d>& point, const std::vector<double>& reach, int depth) {
    Node node{Vector3d::Constant(kInf), Vector3d::Constant(-kInf), 0.0, first, last};
    for (int k = first; k < last; ++k) {
      node.lo = node.lo.cwiseMin(point[order_[k]]);
      node.hi = node.hi.cwiseMax(point[order_[k]]);
      node.reach = std::max(node.reach, reach[order_[k]]);
    }
    const int index = static_cast<int>(nodes_.size());
    nodes_.push_back(node);
    if (last - first <= kLeafSize || depth >= kMaxTreeDepth) return index;
    int axis = 0;
    (node.hi - node.lo).maxCoeff(&axis);
    const int middle = first + (last - first) / 2;
    std::nth_element(order_.begin() + first, order_.begin() + middle, order_.begin() + last,
                     [&](int a, int b) { return point[a][axis] < point[b][axis]; });
    const int left = build(first, middle, point, reach, depth + 1);
    const int right = build(middle, last, point, reach, depth + 1);
    nodes_[index].left = left;
    nodes_[index].right = right;
    return index;
  }

  // Its samples lie within the box grown by drift * reach.
  static double lower_distance2(const Node& node, const Vector3d& y, double drift) {
    const Vector3d below = (node.lo - y).cwiseMax(0.0), above = (y - node.hi).cwiseMax(0.0);
    const double box2 = (below + above).squaredNorm();
    const double grown = drift * node.reach;
    if (grown == 0) return box2;
    const double gap = std::max(std::sqrt(box2) - grown, 0.0);
    return gap * gap;
  }

  std::vector<Node> nodes_;
  std::vector<int> order_;
};

// The nearest camera-facing sample nearer than best2 (if any), in nodes marked as holding one
// (marks: null for all nodes).
struct NearestFacing {
  const Shape& shape;
  Vector3d camera_offset;
  const std::vector<uint8_t>* marks;
  double best2 = kInf;
  int best = -1;
  bool enter(int node, double lower2, double) const { return lower2 < best2 && (marks == nullptr || (*marks)[node]); }
  void operator()(int j, double d2) {
    if (d2 < best2 && faces_camera(shape, j, camera_offset)) {
      best2 = d2;
      best = j;
    }
  }
};

// The kCandidates nearest samples, facing or not, nearest first, and two floors under the
// others: their least distance now, and their least distance less skin times their reach (what
// no weights within `skin` of these can bring them nearer than).
struct NearestSamples {
  NearestSamples(const std::vector<double>& sample_reach, double weight_skin, std::vector<uint64_t>& listed_in, uint64_t listing)
      : reach(sample_reach), skin(weight_skin), listed(listed_in), stamp(listing) {}
  const std::vector<double>& reach;
  double skin;
  std::vector<uint64_t>& listed;  // listed[j] == stamp: j is in the list
  uint64_t stamp;
  int count = 0;
  std::array<int, kCandidates> sample;
  std::array<double, kCandidates> d2;
  double floor2 = kInf;        // squared
  double skin_floor = kInf;

  double list_bound2() const { return count < kCandidates ? kInf : d2[kCandidates - 1]; }
  // A node is searched while it may hold a sample nearer than the others found so far (floor2 is
  // at least list_bound2), or one whose reach may take it below the skin floor.
  bool enter(int, double lower2, double node_reach) const {
    if (lower2 < floor2) return true;
    const double grown = skin * node_reach;
    return grown > 0 && std::sqrt(lower2) - grown < skin_floor;
  }
  void operator()(int j, double dist2) {
    if (listed[j] == stamp) return;  // offered again (the search starts from the old candidates)
    if (dist2 >= list_bound2()) return unlist(j, dist2);
    int at = count;
    if (count == kCandidates) {
      --at;
      listed[sample[at]] = 0;
      unlist(sample[at], d2[at]);
    } else {
      ++count;
    }
    for (; at > 0 && d2[at - 1] > dist2; --at) {
      d2[at] = d2[at - 1];
      sample[at] = sample[at - 1];
    }
    d2[at] = dist2;
    sample[at] = j;
    listed[j] = stamp;
  }
  void unlist(int j, double dist2) {
    floor2 = std::min(floor2, dist2);
    if (skin > 0) skin_floor = std::min(skin_floor, std::sqrt(dist2) - skin * reach[j]);
  }
};

// A tree per section, built for one weight vector.
struct TreeSet {
  std::vector<double> weights;
  std::vector<SampleTree> by_section;
  uint64_t used = 0;
};

TreeSet make_trees(const SampleTable& table, const Shape& shape) {
  TreeSet trees;
  trees.weights = shape.weights;
  for (const std::vector<int>& samples : table.by_section) trees.by_section.emplace_back(samples, shape.point, table.reach);
  return trees;
}

// What a point set remembers of each point's searches (model frame), so that the next evaluation
// can often answer without one. All are exact bounds, so an answer from them is the one a search
// would give (ties aside).
struct Recall {
  // Its candidates: while the weights stay within kWeightSkin of `anchor_weights`, no unlisted
  // sample is nearer `anchor` than `floor`.
  Vector3d anchor;
  double floor = -kInf;
  double list_reach = 0;  // the candidates' largest reach
  int count = -1;         // how many are listed (-1: none yet)
  // Its last answer: the other candidates were then at least `others` from `asked`.
  Vector3d asked;
  double others = -kInf;
  int paired = -1;
};

struct PointSet {
  DepthPoints points;
  std::vector<Recall> recall;
  std::vector<int> candidates;           // kCandidates per point
  std::vector<double> anchor_weights;    // n per point: the weights when listed
  std::vector<double> asked_weights;     // n per point: the weights of the last answer
  PointSet(DepthPoints p, size_t n)
      : points(std::move(p)),
        recall(points.size()),
        candidates(points.size() * kCandidates),
        anchor_weights(points.size() * n),
        asked_weights(points.size() * n) {}
  size_t size() const { return points.size(); }
};

// The nearest facing listed sample and, of the others listed, the distance of the nearest.
struct ListScan {
  int best = -1;
  double best2 = kInf;
  double other2 = kInf;
};

ListScan scan_listed(const int* listed, int count, const Vector3d& y, const Shape& shape, const Vector3d& camera_offset) {
  ListScan scan;
  int nearest = -1;
  double nearest2 = kInf, second2 = kInf;
  for (int c = 0; c < count; ++c) {
    const int j = listed[c];
    const double d2 = (shape.point[j] - y).squaredNorm();
    if (d2 < nearest2) {
      second2 = nearest2;
      nearest2 = d2;
      nearest = j;
    } else if (d2 < second2) {
      second2 = d2;
    }
    if (d2 < scan.best2 && faces_camera(shape, j, camera_offset)) {
      scan.best2 = d2;
      scan.best = j;
    }
  }
  scan.other2 = nearest == scan.best ? second2 : nearest2;
  return scan;
}

// ---------------------------------------------------------------------------------------------
// Pairs and fits.

// python: _pairs' (j, a, normal, e) for one depth point and its point-to-plane residual
// normal . e, kept in the prop's model frame: the camera frame's are these turned by R, and the
// residuals and normal equations do not need them turned (see normal_equations).
struct Pair {
  Vector3d point;     // p_j: the sample relative to the origin (python: R^T a)
  Vector3d normal;    // n_j
  Vector3d residual;  // p_j - R^T (q_i - t) (python: R^T e)
  double plane;
  int sample;
};
using Pairs = std::vector<Pair>;

struct Estimate {
  Matrix3d R;
  Vector3d t;
  VectorXd w;
};

struct Fit {
  Estimate pose;
  double cost;
};

VectorXd to_double(const std::vector<float>& w) {
  VectorXd out(static_cast<Eigen::Index>(w.size()));
  for (size_t k = 0; k < w.size(); ++k) out[static_cast<Eigen::Index>(k)] = w[k];
  return out;
}

std::vector<double> to_vector(const VectorXd& w) { return std::vector<double>(w.data(), w.data() + w.size()); }

bool same_weights(const std::vector<double>& a, const VectorXd& b) {
  return std::equal(a.begin(), a.end(), b.data(), b.data() + b.size());
}

double median(std::vector<double>& values) {
  const size_t half = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + half, values.end());
  const double upper = values[half];
  if (values.size() % 2) return upper;
  return (*std::max_element(values.begin(), values.begin() + half) + upper) / 2;
}

// python: choose. Fits within `margin` of the lowest cost are ties; the last frame's rotation (if
// any) picks among them, else the first.
const Fit& choose(const std::vector<Fit>& fits, double margin, const Matrix3d* previous_R) {
  size_t best = 0;
  for (size_t f = 1; f < fits.size(); ++f)
    if (fits[f].cost < fits[best].cost) best = f;
  std::vector<size_t> near;
  for (size_t f = 0; f < fits.size(); ++f)
    if (fits[f].cost * (1 - margin) <= fits[best].cost) near.push_back(f);
  if (previous_R == nullptr) return fits[near.front()];
  size_t nearest = near.front();
  double largest = (fits[nearest].pose.R.transpose() * *previous_R).trace();  // largest trace: smallest turn
  for (const size_t f : near) {
    const double trace = (fits[f].pose.R.transpose() * *previous_R).trace();
    if (trace > largest) {
      largest = trace;
      nearest = f;
    }
  }
  return rotation_deg(fits[nearest].pose.R, fits[best].pose.R) > kSamePoseDeg ? fits[nearest] : fits[best];
}

// python: distinct_ties. Of `fits`, those within `margin` of `best`'s cost (choose's rule) that are
// another pose than `best` and than each other, in fits' order.
std::vector<const Fit*> distinct_ties(const Fit& best, const std::vector<Fit>& fits, double margin) {
  const auto same = [](const Fit& a, const Fit& b) {
    return rotation_deg(a.pose.R, b.pose.R) <= kSamePoseDeg && (a.pose.w - b.pose.w).norm() <= kTieWeights;
  };
  std::vector<const Fit*> out;
  for (const Fit& f : fits) {
    if (!(f.cost * (1 - margin) <= best.cost) || same(f, best)) continue;
    if (std::none_of(out.begin(), out.end(), [&](const Fit* g) { return same(f, *g); })) out.push_back(&f);
  }
  return out;
}

// A fit as the refinement returns it (the weights as float, as the reference's).
Refinement accepted(const Fit& fit, int points) {
  Pose pose{fit.pose.R, fit.pose.t, {}};
  for (Eigen::Index k = 0; k < fit.pose.w.size(); ++k) pose.weights.push_back(static_cast<float>(fit.pose.w[k]));
  return {pose, points, fit.cost, true, {}};
}

// One evaluation's view of the samples: the weights' layout and trees, and R^T t (the camera
// centre is at -R^T t in the model frame).
struct Evaluation {
  const VectorXd& w;
  const Shape& shape;
  Vector3d camera_offset;
  const TreeSet& trees;
  double tree_drift;  // how far the weights moved since the trees were built
  uint64_t serial;
};

// What a refiner keeps between frames (DepthRefiner::Impl is this).
struct RefinerData {
  Mesh32 mesh;
  Intrinsics k;
  RefineOptions options;
  SampleTable table;
  std::array<Matrix3d, 9> turns = quarter_and_half_turns();
  Shape rigid_shape;  // a rigid prop's one layout and its trees, built once
  TreeSet rigid_trees;

  size_t n_weights() const { return mesh.blend.size(); }
};

// One refine call's working state: caches of layouts and trees for the weight vectors it meets,
// and the search for each depth point's pair.
class Session {
 public:
  explicit Session(const RefinerData& impl)
      : impl_(impl),
        o_(impl.options),
        n_(impl.n_weights()),
        listed_(impl.table.size(), 0),
        facing_marks_(impl.table.by_section.size()) {
    shapes_.reserve(kShapeCache);
    trees_.reserve(kTreeCache);
  }

  // python: _pairs. False where it returns None.
  bool pair_up(PointSet& set, const Estimate& pose, Pairs& out) {
    const Shape& shape = shape_for(pose.w);
    double tree_drift = 0;
    const TreeSet& trees = trees_for(pose.w, shape, tree_drift);
    const Matrix3d Rt = pose.R.transpose();
    const Evaluation now{pose.w, shape, Rt * pose.t, trees, tree_drift, ++evaluations_};
    out.clear();
    out.reserve(set.size());
    for (size_t i = 0; i < set.size(); ++i) {
      const Vector3d& q = set.points.q[i];
      const Vector3d y = Rt * (q - pose.t);
      const int j = nearest_facing(set, i, y, now);
      if (j < 0) continue;
      const Vector3d& p = shape.point[j];
      const Vector3d& n = shape.normal[j];
      const Vector3d e = p - y;
      out.push_back({p, n, e, n.dot(e), j});
    }
    return out.size() > 0 && out.size() >= static_cast<size_t>(o_.min_points);
  }

  // How many times points were paired so far (python: Refinement.pairings).
  int pairings() const { return static_cast<int>(evaluations_); }

  // python: _cost. The capped RMS residual over all `total` points (unpaired ones at the cap).
  double cost(const Pairs& pairs, size_t total) const {
    const double cap2 = o_.fit_cap * o_.fit_cap;
    double plane2 = 0, point2 = 0;
    for (size_t p = 0; p < pairs.size(); ++p) {
      plane2 += std::min(pairs[p].plane * pairs[p].plane, cap2);
      point2 += std::min(pairs[p].residual.squaredNorm(), cap2);
    }
    const double unpaired = static_cast<double>(total - pairs.size()) * cap2 * (1 + o_.point_to_point);
    return std::sqrt((plane2 + o_.point_to_point * point2 + unpaired) / static_cast<double>(total));
  }

  // python: _fit_both. Blend-shape props: the better of weights free and weights held at first.
  // earlier: the fits already made on the same points (a fit that joins one of them ends); every
  // fit made here is appended to `made`.
  Fit fit_both(PointSet& set, const Estimate& from, const Pairs& pairs, std::vector<Fit> earlier, std::vector<Fit>& made) {
    Fit best = fit(set, from, pairs, 0, o_.iterations, earlier);
    made.push_back(best);
    if (n_ > 0) {
      earlier.push_back(best);
      Fit held = fit(set, from, pairs, o_.hold_weights, o_.iterations, earlier);
      made.push_back(held);
      if (held.cost < best.cost) best = std::move(held);
    }
    return best;
  }

  // python: _fit. Levenberg-Marquardt; a step is taken only if it lowers the cost, and the fit ends
  // once a step with everything free lowers it by less than `converged` of it, once it has settled
  // with everything free, after `rejections` trials in a row that did not lower it, or once any
  // step leaves it joined to one of the `earlier` fits (joined). The weights are held for the first
  // `hold_weights` evaluations, fewer when the pose alone settles or is rejected that often.
  Fit fit(PointSet& set, const Estimate& from, const Pairs& start_pairs, int hold_weights, int budget,
          const std::vector<Fit>& earlier = {}) {
    const Eigen::Index unknowns = 6 + static_cast<Eigen::Index>(n_);
    Estimate pose = from;
    Pairs pairs = start_pairs, trial;
    double current = cost(pairs, set.size());
    double damping = o_.damping;
    int evaluations = 1, rejected = 0;
    bool holding = hold_weights > 0;
    MatrixXd H(unknowns, unknowns);
    VectorXd g(unknowns);
    while (evaluations < budget) {
      normal_equations(pairs, pose, from.w, H, g);
      bool step_small = false;
      while (evaluations < budget) {
        holding = holding && evaluations <= hold_weights;
        const Eigen::Index free = holding ? 6 : unknowns;
        if (settled(H, g, free, current, o_.converged)) {
          if (holding) {
            holding = false;
            continue;
          }
          step_small = true;
          break;
        }
        const VectorXd step = damped_step(H, g, free, damping);
        const Estimate next = stepped(pose, step);
        const bool paired = pair_up(set, next, trial);
        ++evaluations;
        const double trial_cost = paired ? cost(trial, set.size()) : kInf;
        if (trial_cost < current) {
          pose = next;
          std::swap(pairs, trial);
          const bool flat = current - trial_cost < o_.converged * current;
          current = trial_cost;
          damping = std::max(damping / kDampingShrink, kDampingFloor);
          rejected = 0;
          step_small = (free == unknowns && (flat || (step.head<3>().norm() < kSmallRotation && step.segment<3>(3).norm() < kSmallTranslation))) ||
                       joined(pose, current, earlier);
          break;
        }
        damping *= kDampingGrow;
        if (o_.rejections > 0 && ++rejected >= o_.rejections) {
          if (holding) {
            holding = false;
            rejected = 0;
            continue;
          }
          step_small = true;
          break;
        }
      }
      if (step_small || damping > kDampingCeiling) break;
    }
    return {pose, current};
  }

  // The fits that choose() picks from (python: DepthRefiner.__call__): from the start, from the
  // last frame's pose when tracking (previous: its finite refinement, else null), and from the best
  // flip when the flip search runs and finds one. `made`: every full fit, free and held (the ties'
  // source).
  std::vector<Fit> fits(PointSet& all, const Estimate& start, const Pairs& start_pairs, const Refinement* previous,
                        std::vector<Fit>& made) {
    std::vector<Fit> out{fit_both(all, start, start_pairs, {}, made)};
    if (previous != nullptr) {
      const Estimate last{previous->pose.R, previous->pose.t, to_double(previous->pose.weights)};
      Pairs pairs;
      if (pair_up(all, last, pairs)) out.push_back(fit_both(all, last, pairs, out, made));
    }
    const Fit& lowest = *std::min_element(out.begin(), out.end(), [](const Fit& a, const Fit& b) { return a.cost < b.cost; });
    if (o_.turns && flips_wanted(lowest.cost, previous))
      if (std::optional<Fit> turned = best_turn(all, lowest, start, out, made)) out.push_back(std::move(*turned));
    return out;
  }

  // python: _joined. Whether a fit at `pose` costing `cost` has joined an earlier fit: turned and
  // shaped as it within joined_deg and joined_weights, and costing more. Going on, it would crawl
  // along that fit's valley (a face sliding in its own plane) to end near it.
  bool joined(const Estimate& pose, double cost, const std::vector<Fit>& earlier) const {
    return o_.joined_deg > 0 && std::any_of(earlier.begin(), earlier.end(), [&](const Fit& e) {
      return cost > e.cost && rotation_deg(pose.R, e.pose.R) <= o_.joined_deg &&
             weight_distance(pose.w.data(), e.pose.w.data()) <= o_.joined_weights;
    });
  }

  // python: _flips_wanted. Whether to run the flip search after fits costing `cost` at best.
  bool flips_wanted(double cost, const Refinement* previous) const {
    if (previous != nullptr) return o_.turns_when_tracking_above <= 0 || cost > o_.turns_when_tracking_above * previous->residual_m;
    return o_.turns_when_cost_above <= 0 || cost > o_.turns_when_cost_above;
  }

  // The flip search (see the reference's _best_turn): each turn, from the fit and from the start,
  // tried briefly on a subset of the points; the best turn_ties of them within turn_ties_within of
  // the fit there, each turned over kSamePoseDeg from every fit made, fitted in full (all of them
  // in `made`, the ties' source); the best of those if it fits better than `fitted`.
  std::optional<Fit> best_turn(PointSet& all, const Fit& fitted, const Estimate& start, const std::vector<Fit>& earlier,
                               std::vector<Fit>& made) {
    PointSet few(subset(all.points, static_cast<size_t>(std::max(o_.turn_points, 0))), n_);
    Pairs pairs;
    if (!pair_up(few, fitted.pose, pairs)) return std::nullopt;
    const double bar = o_.turn_ties_within * cost(pairs, few.size());
    // The reference tries (fit, start) x turns in that order. Each turn from the fit and from the
    // start are computed one after the other here: the two poses are near, so the second finds its
    // points' candidates listed by the first.
    const std::array<const Estimate*, 2> froms = {&fitted.pose, &start};
    std::array<std::optional<Fit>, 2 * std::tuple_size<decltype(impl_.turns)>::value> tried;
    for (size_t t = 0; t < impl_.turns.size(); ++t)
      for (size_t f = 0; f < froms.size(); ++f) {
        const Estimate turned{froms[f]->R * impl_.turns[t], froms[f]->t, froms[f]->w};
        if (pair_up(few, turned, pairs)) tried[f * impl_.turns.size() + t] = fit(few, turned, pairs, o_.turn_evaluations, o_.turn_evaluations);
      }
    std::vector<const Fit*> by_cost;
    for (const std::optional<Fit>& turn : tried)
      if (turn) by_cost.push_back(&*turn);
    std::stable_sort(by_cost.begin(), by_cost.end(), [](const Fit* a, const Fit* b) { return a->cost < b->cost; });
    std::optional<Fit> best;
    int fitted_in_full = 0;
    for (const Fit* turn : by_cost) {
      if (turn->cost > bar || fitted_in_full >= o_.turn_ties) break;
      if (std::any_of(made.begin(), made.end(), [&](const Fit& m) { return rotation_deg(turn->pose.R, m.pose.R) < kSamePoseDeg; }))
        continue;  // a turn back onto a fit already made
      ++fitted_in_full;
      if (!pair_up(all, turn->pose, pairs)) continue;
      Fit full = fit_both(all, turn->pose, pairs, earlier, made);
      if (!best || full.cost < best->cost) best = std::move(full);
    }
    if (best && best->cost < fitted.cost) return best;
    return std::nullopt;
  }

 private:
  // python: _normal_equations. Gauss-Newton H, g (means over pairs, Tukey-weighted on the
  // point-to-plane residual) for (small rotation about the origin, translation, weights), in the
  // camera frame as the reference's.
  void normal_equations(const Pairs& pairs, const Estimate& pose, const VectorXd& w_start, MatrixXd& H, VectorXd& g) {
    const double c = kTukeyC * std::max(o_.min_scale, kMadToSigma * median_abs_plane(pairs));
    switch (n_) {  // fixed sizes for the usual few weights: the sums per pair are the hot loop
      case 0: return sum_normal_equations<6>(pairs, pose, w_start, c, H, g);
      case 1: return sum_normal_equations<7>(pairs, pose, w_start, c, H, g);
      case 2: return sum_normal_equations<8>(pairs, pose, w_start, c, H, g);
      case 3: return sum_normal_equations<9>(pairs, pose, w_start, c, H, g);
      default: return sum_normal_equations<Eigen::Dynamic>(pairs, pose, w_start, c, H, g);
    }
  }

  // M unknowns: 6 + the weights (or Eigen::Dynamic). Tukey scale c.
  template <int M>
  void sum_normal_equations(const Pairs& pairs, const Estimate& pose, const VectorXd& w_start, double c, MatrixXd& H, VectorXd& g) {
    constexpr int N = M == Eigen::Dynamic ? Eigen::Dynamic : M - 6;
    using VectorM = Eigen::Matrix<double, M, 1>;
    using MatrixM = Eigen::Matrix<double, M, M>;
    const auto n = static_cast<Eigen::Index>(n_), m = 6 + n;
    // Everything in the model frame (p, n, e of the pairs; b_k = B_k(sample), the sample's blend
    // offsets). Point-to-plane: J = d(plane)/d(unknowns) = [p x n, n, n . b_k].
    MatrixM plane_H = MatrixM::Zero(m, m);
    VectorM plane_g = VectorM::Zero(m), J(m);
    // Point-to-point, J = [-[p]x, I, B]: the pose block of J^T J from sums of p, p p^T and |p|^2.
    MatrixM point_H = MatrixM::Zero(m, m);
    VectorM point_g = VectorM::Zero(m);
    double total = 0, arm2 = 0;
    Vector3d arm_sum = Vector3d::Zero();
    Matrix3d arm_outer = Matrix3d::Zero();
    Eigen::Matrix<double, 3, N> B(3, n);
    const auto weights_of = [n](VectorM& v) { return v.template segment<N>(6, n); };
    for (const Pair& pair : pairs) {
      const double u = pair.plane / c;
      if (!(std::abs(pair.plane) < c)) continue;
      const double tw = (1 - u * u) * (1 - u * u);  // Tukey's biweight
      const Vector3d& arm = pair.point;
      const Vector3d& nrm = pair.normal;
      const Vector3d& e = pair.residual;
      J.template head<3>() = arm.cross(nrm);
      J.template segment<3>(3) = nrm;
      if constexpr (N != 0) {
        for (Eigen::Index k = 0; k < n; ++k) B.col(k) = impl_.table.blend[k][pair.sample];
        weights_of(J) = B.transpose() * nrm;
        Matrix3d arm_x;
        arm_x << 0, -arm.z(), arm.y(), arm.z(), 0, -arm.x(), -arm.y(), arm.x(), 0;
        point_H.template block<3, N>(0, 6, 3, n).noalias() += tw * (arm_x * B);
        point_H.template block<3, N>(3, 6, 3, n) += tw * B;
        point_H.template block<N, N>(6, 6, n, n).noalias() += tw * (B.transpose() * B);
        weights_of(point_g).noalias() += tw * (B.transpose() * e);
      }
      plane_H.noalias() += (tw * J) * J.transpose();
      plane_g += (tw * pair.plane) * J;
      total += tw;
      arm2 += tw * arm.squaredNorm();
      arm_sum += tw * arm;
      arm_outer.noalias() += (tw * arm) * arm.transpose();
      point_g.template head<3>() += tw * arm.cross(e);
      point_g.template segment<3>(3) += tw * e;
    }
    point_H.template topLeftCorner<3, 3>() = arm2 * Matrix3d::Identity() - arm_outer;
    point_H.template block<3, 3>(0, 3) << 0, -arm_sum.z(), arm_sum.y(), arm_sum.z(), 0, -arm_sum.x(), -arm_sum.y(), arm_sum.x(), 0;
    point_H.template block<3, 3>(3, 3) = total * Matrix3d::Identity();
    // Summed in the model frame; the camera frame's Jacobians are these times T^T, T = diag(R, R, I).
    MatrixM T = MatrixM::Identity(m, m);
    T.template topLeftCorner<3, 3>() = pose.R;
    T.template block<3, 3>(3, 3) = pose.R;
    const double mean = std::max(total, 1.0);
    const MatrixM model_H = plane_H + o_.point_to_point * MatrixM(point_H.template selfadjointView<Eigen::Upper>());
    H = T * model_H * T.transpose() / mean;
    g = T * (plane_g + o_.point_to_point * point_g) / mean;
    if (n > 0) {
      H.bottomRightCorner(n, n).diagonal().array() += o_.weight_prior;
      g.tail(n) += o_.weight_prior * (pose.w - w_start);
    }
  }

  double median_abs_plane(const Pairs& pairs) {
    scratch_.resize(pairs.size());
    for (size_t p = 0; p < pairs.size(); ++p) scratch_[p] = std::abs(pairs[p].plane);
    return median(scratch_);
  }

  // The damped Gauss-Newton step over the first `free` unknowns (the rest held at 0).
  static VectorXd damped_step(const MatrixXd& H, const VectorXd& g, Eigen::Index free, double damping) {
    const MatrixXd Hf = H.topLeftCorner(free, free);
    MatrixXd A = Hf;
    A.diagonal() += damping * Hf.diagonal() + VectorXd::Constant(free, kRidge);
    VectorXd step = VectorXd::Zero(H.rows());
    step.head(free) = -A.partialPivLu().solve(g.head(free));
    return step;
  }

  // python: settled. Whether the normal equations over the first `free` unknowns promise no step
  // lowering `cost` by `share` of it (the Gauss-Newton step's predicted drop of the squared cost).
  static bool settled(const MatrixXd& H, const VectorXd& g, Eigen::Index free, double cost, double share) {
    const double gain = -g.head(free).dot(damped_step(H, g, free, 0.0).head(free));
    return gain < (1 - (1 - share) * (1 - share)) * cost * cost;
  }

  // R <- exp(step_rot) R, t += step_t, weights clipped to 0-1.
  Estimate stepped(const Estimate& pose, const VectorXd& step) const {
    Estimate next{rotation_from_vector(step.head<3>()) * pose.R, pose.t + step.segment<3>(3), pose.w};
    if (n_ > 0) next.w = (pose.w + step.tail(static_cast<Eigen::Index>(n_))).cwiseMax(0.0).cwiseMin(1.0);
    return next;
  }

  // |a - b| over the weights (0 for a rigid prop).
  double weight_distance(const double* a, const double* b) const {
    if (n_ == 0) return 0;
    double d2 = 0;
    for (size_t k = 0; k < n_; ++k) d2 += (a[k] - b[k]) * (a[k] - b[k]);
    return std::sqrt(d2);
  }

  // The nearest camera-facing sample of point i's section (-1: none), the one a search over the
  // section's facing samples gives (python: cKDTree(x_all[cand]).query), found in turn from: the
  // point's last answer, if nothing else can have come nearer; its candidates, if no unlisted
  // sample can have come nearer; its candidates listed afresh; a search of the facing samples.
  int nearest_facing(PointSet& set, size_t i, const Vector3d& y, const Evaluation& now) {
    const int section = set.points.section[i];
    if (static_cast<size_t>(section) >= now.trees.by_section.size() || !section_faces(section, now)) return -1;
    Recall& r = set.recall[i];
    double* asked_w = set.asked_weights.data() + i * n_;
    double* anchor_w = set.anchor_weights.data() + i * n_;
    int* listed = set.candidates.data() + i * kCandidates;
    const auto answer = [&](int j, double others) {
      r.paired = j;
      r.asked = y;
      r.others = others;
      std::copy(now.w.data(), now.w.data() + n_, asked_w);
      return j;
    };
    const SampleTree& tree = now.trees.by_section[section];
    if (r.count >= 0) {
      const bool fresh = weight_distance(now.w.data(), anchor_w) <= kWeightSkin;  // else the floor does not hold
      const double unlisted = r.floor - (y - r.anchor).norm();  // no unlisted sample is nearer than this
      if (fresh && r.paired >= 0) {
        const double others = r.others - (y - r.asked).norm() - weight_distance(now.w.data(), asked_w) * r.list_reach;
        const double d = (now.shape.point[r.paired] - y).norm();
        if (d <= unlisted && d <= others && faces_camera(now.shape, r.paired, now.camera_offset)) return r.paired;
      }
      const ListScan scan = scan_listed(listed, r.count, y, now.shape, now.camera_offset);
      if (fresh && scan.best >= 0 && std::sqrt(scan.best2) <= unlisted) return answer(scan.best, std::sqrt(scan.other2));
      if (scan.best < 0 && r.count < kCandidates) return answer(-1, -kInf);  // the whole section listed, none facing
      if (fresh && scan.best < 0) {  // none listed faces: a search of the facing samples
        return answer(search_facing(tree, section, y, now), -kInf);
      }
    }
    NearestSamples near{impl_.table.reach, n_ > 0 ? kWeightSkin : 0.0, listed_, ++listings_};
    for (int c = 0; c < std::max(r.count, 0); ++c) near(listed[c], (now.shape.point[listed[c]] - y).squaredNorm());
    tree.search(y, now.shape.point, now.tree_drift, near);
    r.anchor = y;
    r.count = near.count;
    r.floor = n_ > 0 ? near.skin_floor : std::sqrt(near.floor2);
    r.list_reach = 0;
    for (int c = 0; c < near.count; ++c) {
      listed[c] = near.sample[c];
      r.list_reach = std::max(r.list_reach, impl_.table.reach[near.sample[c]]);
    }
    std::copy(now.w.data(), now.w.data() + n_, anchor_w);
    const ListScan scan = scan_listed(listed, r.count, y, now.shape, now.camera_offset);
    if (scan.best >= 0 && scan.best2 <= near.floor2) return answer(scan.best, std::sqrt(scan.other2));
    if (near.count < kCandidates) return answer(-1, -kInf);  // the whole section listed, none facing
    return answer(search_facing(tree, section, y, now), -kInf);
  }

  // Whether any sample of the section faces the camera (python: `if len(cand) == 0: continue`).
  bool section_faces(int section, const Evaluation& now) {
    FacingMarks& marks = facing_marks_[section];
    if (marks.any_evaluation != now.serial) {
      const std::vector<int>& samples = impl_.table.by_section[section];
      marks.any = std::any_of(samples.begin(), samples.end(), [&](int j) { return faces_camera(now.shape, j, now.camera_offset); });
      marks.any_evaluation = now.serial;
    }
    return marks.any;
  }

  // The nearest facing sample by a tree search that skips nodes with none facing.
  int search_facing(const SampleTree& tree, int section, const Vector3d& y, const Evaluation& now) {
    FacingMarks& marks = facing_marks_[section];
    if (marks.nodes_evaluation != now.serial) {  // marked once per evaluation, when first needed
      tree.mark([&](int j) { return faces_camera(now.shape, j, now.camera_offset); }, marks.nodes);
      marks.nodes_evaluation = now.serial;
    }
    NearestFacing facing{now.shape, now.camera_offset, &marks.nodes};
    tree.search(y, now.shape.point, now.tree_drift, facing);
    return facing.best;
  }

  // The samples laid out for weights w (a rigid prop's one layout).
  const Shape& shape_for(const VectorXd& w) {
    if (n_ == 0) return impl_.rigid_shape;
    for (Shape& shape : shapes_)
      if (same_weights(shape.weights, w)) {
        shape.used = ++clock_;
        return shape;
      }
    Shape& slot = shapes_.size() < kShapeCache ? shapes_.emplace_back() : least_recent(shapes_);
    lay_out(slot, impl_.mesh, impl_.table, to_vector(w));
    slot.used = ++clock_;
    return slot;
  }

  // Trees for weights w, and how far the weights moved since they were built.
  const TreeSet& trees_for(const VectorXd& w, const Shape& shape, double& drift) {
    drift = 0;
    if (n_ == 0) return impl_.rigid_trees;
    TreeSet* best = nullptr;
    for (TreeSet& trees : trees_) {
      const double d = weight_distance(w.data(), trees.weights.data());
      if (d <= kTreeDrift && (best == nullptr || d < drift)) {
        best = &trees;
        drift = d;
      }
    }
    if (best == nullptr) {
      best = trees_.size() < kTreeCache ? &trees_.emplace_back() : &least_recent(trees_);
      *best = make_trees(impl_.table, shape);
      drift = 0;
    }
    best->used = ++clock_;
    return *best;
  }

  template <class T>
  static T& least_recent(std::vector<T>& cache) {
    return *std::min_element(cache.begin(), cache.end(), [](const T& a, const T& b) { return a.used < b.used; });
  }

  // Per section, for one evaluation each: whether any sample faces the camera, and which tree
  // nodes hold one.
  struct FacingMarks {
    uint64_t any_evaluation = 0;
    bool any = false;
    uint64_t nodes_evaluation = 0;
    std::vector<uint8_t> nodes;
  };

  const RefinerData& impl_;
  const RefineOptions& o_;
  const size_t n_;
  uint64_t evaluations_ = 0;
  uint64_t listings_ = 0;
  std::vector<uint64_t> listed_;  // per sample: the listing that holds it (NearestSamples)
  std::vector<FacingMarks> facing_marks_;
  std::vector<Shape> shapes_;
  std::vector<TreeSet> trees_;
  std::vector<double> scratch_;
  uint64_t clock_ = 0;
};

}  // namespace

double rotation_deg(const Matrix3d& a, const Matrix3d& b) {
  const double cos = ((a.transpose() * b).trace() - 1) / 2;
  return std::acos(std::clamp(cos, -1.0, 1.0)) * (180.0 / kPi);  // np.degrees
}

struct DepthRefiner::Impl : RefinerData {};

// ---------------------------------------------------------------------------------------------

// python: refine.splitmix64. Uniform doubles in [0, 1), the reference's generator.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  double next() {
    state_ += 0x9E3779B97F4A7C15ull;
    uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }

 private:
  uint64_t state_;
};

// python: SurfaceSamples.__init__, draw for draw: faces by area (the inverse of the running sum
// of areas, summed in the same order), then a point uniform over the face.
SurfaceSamples make_surface_samples(const PropModel& model, int count, uint64_t seed) {
  SurfaceSamples out;
  const Eigen::Index F = model.faces.rows();
  std::vector<double> running(static_cast<size_t>(F));
  double total = 0;
  for (Eigen::Index f = 0; f < F; ++f) {
    const Vector3d v0 = model.vertices.row(model.faces(f, 0)), v1 = model.vertices.row(model.faces(f, 1)),
                   v2 = model.vertices.row(model.faces(f, 2));
    const Vector3d a = v1 - v0, b = v2 - v0;
    const double cx = a.y() * b.z() - a.z() * b.y(), cy = a.z() * b.x() - a.x() * b.z(), cz = a.x() * b.y() - a.y() * b.x();
    total += 0.5 * std::sqrt(cx * cx + cy * cy + cz * cz);  // as numpy's cross and cumsum
    running[static_cast<size_t>(f)] = total;
  }
  if (count <= 0 || F == 0 || !(total > 0)) return out;
  SplitMix64 draws(seed);
  for (int s = 0; s < count; ++s) {
    const double u = draws.next(), r1 = std::sqrt(draws.next()), r2 = draws.next();
    const auto at = std::upper_bound(running.begin(), running.end(), u * total);  // searchsorted(side="right")
    out.face.push_back(static_cast<int32_t>(std::min<ptrdiff_t>(at - running.begin(), F - 1)));
    out.bary.emplace_back(1 - r1, r1 * (1 - r2), r1 * r2);
  }
  return out;
}

DepthRefiner::DepthRefiner(const PropModel& model, const Intrinsics& k, const RefineOptions& options, SurfaceSamples samples) {
  auto impl = std::make_shared<Impl>();
  impl->mesh = mesh32(model);
  impl->k = k;
  impl->options = options;
  impl->table = make_sample_table(model, samples);
  if (impl->n_weights() == 0) {
    lay_out(impl->rigid_shape, impl->mesh, impl->table, {});
    impl->rigid_trees = make_trees(impl->table, impl->rigid_shape);
  }
  impl_ = std::move(impl);
}

Refinement DepthRefiner::refine(const cv::Mat& sections, const cv::Mat& depth, const Pose& start,
                                const std::optional<Refinement>& previous) const {
  const Impl& impl = *impl_;
  const RefineOptions& o = impl.options;
  const size_t n = impl.n_weights();
  if (start.weights.size() != n || (previous && previous->pose.weights.size() != n))
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "refine: the prop has " + std::to_string(n) + " weights");
  PointSet all(depth_points(sections, depth, impl.k, o), n);
  Refinement unchanged{start, static_cast<int>(all.size()), kNaN, false, {}};
  if (all.size() < static_cast<size_t>(std::max(o.min_points, 0)) || !all_finite(start.R, start.t, start.weights))
    return unchanged;
  Session session(impl);
  const Estimate from{start.R, start.t, to_double(start.weights)};
  Pairs pairs;
  if (!session.pair_up(all, from, pairs)) {
    unchanged.pairings = session.pairings();
    return unchanged;
  }
  unchanged.residual_m = session.cost(pairs, all.size());
  const bool tracking = previous && all_finite(previous->pose.R, previous->pose.t, previous->pose.weights);
  const Refinement* last = tracking ? &*previous : nullptr;
  std::vector<Fit> made;
  const std::vector<Fit> fits = session.fits(all, from, pairs, last, made);
  unchanged.pairings = session.pairings();
  const Fit& best = choose(fits, o.turn_margin, last ? &last->pose.R : nullptr);
  if (!(best.cost < unchanged.residual_m)) return unchanged;
  const int points = static_cast<int>(all.size());
  Refinement out = accepted(best, points);
  out.pairings = session.pairings();
  for (const Fit* tie : distinct_ties(best, made, o.tie_margin)) out.ties.push_back(accepted(*tie, points));
  return out;
}

}  // namespace vrp
