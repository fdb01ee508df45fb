// SurfaceMap files: the map's own binary format (every attribute, versioned, checksummed), plain
// OctoMap .bt for octovis, and a PLY of the surface voxels. The format is described in
// docs/MAPPING.md; keep the two in step.

#include <octomap/OcTree.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>

#include "ferroclimb/core/atomic_file.h"
#include "ferroclimb/core/errors.h"
#include "ferroclimb/mapping/surface_map.h"
#include "surface_map_impl.h"

namespace ferroclimb {

using mapping_detail::MapState;
using mapping_detail::SurfaceNode;

namespace {

constexpr char kMagic[8] = {'\x89', 'F', 'C', 'S', 'M', 'A', 'P', '\n'};
constexpr uint32_t kVersion = 1;
// Bytes before the payload: magic, version, header size, payload size, payload CRC-32.
constexpr uint32_t kPreambleBytes = 8 + 4 + 4 + 8 + 4;
// Per node: log-odds, normal, quality (4 floats), plane id, observations, support, offset[3],
// child mask.
constexpr size_t kNodeBytes = 4 * 5 + 4 + 4 + 2 + 3 + 1;

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320), as zip and PNG use.
uint32_t crc32(const uint8_t* data, size_t n) {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

/// Little-endian writer into a byte buffer.
class Writer {
 public:
  template <typename T>
  void put(T v) {
    static_assert(std::is_arithmetic_v<T>);
    uint8_t bytes[sizeof(T)];
    std::memcpy(bytes, &v, sizeof(T));  // x86-64 and aarch64 Linux are little-endian
    buf.insert(buf.end(), bytes, bytes + sizeof(T));
  }
  void putVec(const Eigen::Vector3d& v) {
    for (int i = 0; i < 3; ++i) put<double>(v[i]);
  }
  std::vector<uint8_t> buf;
};

/// Bounds-checked little-endian reader; every failure names the file.
class Reader {
 public:
  Reader(const uint8_t* data, size_t size, const std::string& path)
      : data_(data), size_(size), path_(path) {}
  template <typename T>
  T get(const char* what) {
    if (pos_ + sizeof(T) > size_) fail(std::string("truncated while reading ") + what);
    T v;
    std::memcpy(&v, data_ + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  double getFinite(const char* what) {
    const double v = get<double>(what);
    if (!std::isfinite(v)) fail(std::string(what) + " is not a finite number");
    return v;
  }
  Eigen::Vector3d getVec(const char* what) {
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = getFinite(what);
    return v;
  }
  size_t pos() const { return pos_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(path_ + ": not a valid SurfaceMap file: " + why);
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  const std::string& path_;
};

void writeConfig(Writer& w, const SurfaceMapConfig& c) {
  for (double v : {c.resolution_m, c.prob_hit, c.prob_miss, c.occupancy_threshold, c.clamp_min,
                   c.clamp_max, c.max_range_m, c.max_range_unlabelled_m, c.label_tolerance_m,
                   c.label_tolerance_per_m2, c.min_plane_fraction, c.unlabelled_quality,
                   c.carve_margin_m, c.carve_min_cell_m, c.carve_max_cell_m, c.carve_fine_depth_m,
                   c.plane_normal_tolerance_deg, c.plane_offset_tolerance_m, c.plane_gap_m})
    w.put<double>(v);
  w.put<int32_t>(c.pixel_stride);
  w.put<int32_t>(c.min_points_per_voxel);
  w.put<int32_t>(c.min_points_for_local_normal);
  w.put<uint8_t>(c.snap_to_planes ? 1 : 0);
  w.put<uint8_t>(c.carve_free_space ? 1 : 0);
  w.put<uint8_t>(c.unknown_space == UnknownSpace::kFree ? 1 : 0);
}

SurfaceMapConfig readConfig(Reader& r) {
  SurfaceMapConfig c;
  double* fields[] = {&c.resolution_m,
                      &c.prob_hit,
                      &c.prob_miss,
                      &c.occupancy_threshold,
                      &c.clamp_min,
                      &c.clamp_max,
                      &c.max_range_m,
                      &c.max_range_unlabelled_m,
                      &c.label_tolerance_m,
                      &c.label_tolerance_per_m2,
                      &c.min_plane_fraction,
                      &c.unlabelled_quality,
                      &c.carve_margin_m,
                      &c.carve_min_cell_m,
                      &c.carve_max_cell_m,
                      &c.carve_fine_depth_m,
                      &c.plane_normal_tolerance_deg,
                      &c.plane_offset_tolerance_m,
                      &c.plane_gap_m};
  for (double* f : fields) *f = r.getFinite("configuration");
  c.pixel_stride = r.get<int32_t>("configuration");
  c.min_points_per_voxel = r.get<int32_t>("configuration");
  c.min_points_for_local_normal = r.get<int32_t>("configuration");
  c.snap_to_planes = r.get<uint8_t>("configuration") != 0;
  c.carve_free_space = r.get<uint8_t>("configuration") != 0;
  c.unknown_space = r.get<uint8_t>("configuration") ? UnknownSpace::kFree : UnknownSpace::kOccupied;
  return c;
}

void writeNodes(Writer& w, const mapping_detail::SurfaceOcTree& tree, const SurfaceNode* node) {
  w.put<float>(node->getLogOdds());
  for (int i = 0; i < 3; ++i) w.put<float>(node->n[i]);
  w.put<float>(node->quality);
  w.put<int32_t>(node->plane_id);
  w.put<uint32_t>(node->observations);
  w.put<uint16_t>(node->support);
  for (int i = 0; i < 3; ++i) w.put<int8_t>(node->offset[i]);
  uint8_t mask = 0;
  if (tree.nodeHasChildren(node))
    for (unsigned i = 0; i < 8; ++i)
      if (tree.nodeChildExists(node, i)) mask |= uint8_t(1u << i);
  w.put<uint8_t>(mask);
  for (unsigned i = 0; i < 8; ++i)
    if (mask & (1u << i)) writeNodes(w, tree, tree.getNodeChild(node, i));
}

/// Reads one node's payload into `node` and returns its child mask.
uint8_t readNode(Reader& r, SurfaceNode& node, unsigned depth, int plane_count) {
  const float log_odds = r.get<float>("a node");
  if (!std::isfinite(log_odds)) r.fail("a node's occupancy is not finite");
  node.setLogOdds(log_odds);
  for (int i = 0; i < 3; ++i) {
    node.n[i] = r.get<float>("a node");
    if (!std::isfinite(node.n[i])) r.fail("a node's normal is not finite");
  }
  node.quality = r.get<float>("a node");
  if (!(node.quality >= 0.f && node.quality <= 1.f)) r.fail("a node's quality is outside 0..1");
  node.plane_id = r.get<int32_t>("a node");
  if (node.plane_id < -1 || node.plane_id >= plane_count)
    r.fail("a node names plane " + std::to_string(node.plane_id) + " of " +
           std::to_string(plane_count));
  node.observations = r.get<uint32_t>("a node");
  node.support = r.get<uint16_t>("a node");
  for (int i = 0; i < 3; ++i) node.offset[i] = r.get<int8_t>("a node");
  const uint8_t mask = r.get<uint8_t>("a node");
  if (depth == 16 && mask != 0) r.fail("a leaf voxel has children");
  return mask;
}

void readChildren(Reader& r, mapping_detail::SurfaceOcTree& tree, SurfaceNode* node, uint8_t mask,
                  unsigned depth, int plane_count, size_t& remaining) {
  for (unsigned i = 0; i < 8; ++i) {
    if (!(mask & (1u << i))) continue;
    if (remaining == 0) r.fail("more nodes than the header says");
    --remaining;
    SurfaceNode* child = tree.createNodeChild(node, i);
    const uint8_t child_mask = readNode(r, *child, depth + 1, plane_count);
    readChildren(r, tree, child, child_mask, depth + 1, plane_count, remaining);
  }
}

}  // namespace

void SurfaceMap::save(const std::string& path) const {
  const MapState& m = *impl_;
  Writer payload;
  writeConfig(payload, m.config);
  payload.put<uint32_t>(static_cast<uint32_t>(m.planes.size()));
  for (size_t i = 0; i < m.planes.size(); ++i) {
    const MapPlane& p = m.planes[i];
    const mapping_detail::PlaneMoments& mo = m.moments[i];
    payload.put<int32_t>(p.id);
    payload.putVec(p.n_world);
    payload.put<double>(p.d);
    payload.putVec(p.centroid_world);
    payload.put<uint8_t>(p.planar ? 1 : 0);
    payload.put<int32_t>(p.frames);
    payload.put<int32_t>(p.merged_into);
    payload.put<double>(mo.count);
    payload.putVec(mo.sum);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) payload.put<double>(mo.sum_outer(r, c));
    payload.put<uint8_t>(mo.bounds.isEmpty() ? 0 : 1);
    if (!mo.bounds.isEmpty()) {
      payload.putVec(mo.bounds.min());
      payload.putVec(mo.bounds.max());
    }
  }
  payload.put<int32_t>(m.frames);
  payload.put<uint32_t>(static_cast<uint32_t>(m.trajectory.size()));
  for (const Eigen::Isometry3d& T : m.trajectory) {
    payload.putVec(T.translation());
    const Eigen::Quaterniond q(T.linear());
    for (double v : {q.w(), q.x(), q.y(), q.z()}) payload.put<double>(v);
  }
  const SurfaceNode* root = m.tree.rootNode();
  payload.put<uint64_t>(root ? m.tree.size() : 0);
  if (root) writeNodes(payload, m.tree, root);

  Writer file;
  for (char c : kMagic) file.put<char>(c);
  file.put<uint32_t>(kVersion);
  file.put<uint32_t>(kPreambleBytes);
  file.put<uint64_t>(payload.buf.size());
  file.put<uint32_t>(crc32(payload.buf.data(), payload.buf.size()));
  writeFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(file.buf.data()), std::streamsize(file.buf.size()));
    out.write(reinterpret_cast<const char*>(payload.buf.data()),
              std::streamsize(payload.buf.size()));
    out.close();
    return bool(out);
  });
}

SurfaceMap SurfaceMap::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the map file");
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path + ": cannot read the map file");
  Reader head(bytes.data(), bytes.size(), path);
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    head.fail("it does not start with the SurfaceMap signature (is it an OctoMap .ot/.bt?)");
  for (size_t i = 0; i < sizeof(kMagic); ++i) head.get<char>("the signature");
  const uint32_t version = head.get<uint32_t>("the header");
  if (version != kVersion)
    head.fail("format version " + std::to_string(version) + ", this program reads version " +
              std::to_string(kVersion));
  const uint32_t header_bytes = head.get<uint32_t>("the header");
  const uint64_t payload_bytes = head.get<uint64_t>("the header");
  const uint32_t crc = head.get<uint32_t>("the header");
  if (header_bytes != kPreambleBytes) head.fail("unexpected header size");
  if (bytes.size() - header_bytes != payload_bytes)
    head.fail(bytes.size() - header_bytes < payload_bytes
                  ? "truncated: " + std::to_string(payload_bytes) + " bytes of data expected, " +
                        std::to_string(bytes.size() - header_bytes) + " present"
                  : "trailing bytes after the data");
  const uint8_t* data = bytes.data() + header_bytes;
  if (crc32(data, payload_bytes) != crc) head.fail("checksum mismatch (the file is corrupt)");

  Reader r(data, payload_bytes, path);
  const SurfaceMapConfig config = readConfig(r);
  try {
    validateConfig(config);
  } catch (const InputError& e) {
    r.fail(e.what());
  }
  SurfaceMap map(config);
  MapState& m = *map.impl_;
  const uint32_t plane_count = r.get<uint32_t>("the plane count");
  if (plane_count > payload_bytes / 8) r.fail("implausible plane count");
  for (uint32_t i = 0; i < plane_count; ++i) {
    MapPlane& p = m.newPlane();
    mapping_detail::PlaneMoments& mo = m.moments.back();
    if (r.get<int32_t>("a plane") != static_cast<int32_t>(i)) r.fail("plane ids out of order");
    p.n_world = r.getVec("a plane normal");
    p.d = r.getFinite("a plane offset");
    p.centroid_world = r.getVec("a plane centroid");
    p.planar = r.get<uint8_t>("a plane") != 0;
    p.frames = r.get<int32_t>("a plane");
    p.merged_into = r.get<int32_t>("a plane");
    if (p.merged_into < -1 || p.merged_into >= static_cast<int32_t>(i))
      r.fail("plane " + std::to_string(i) + " is merged into an invalid plane");
    mo.count = r.getFinite("plane moments");
    mo.sum = r.getVec("plane moments");
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) mo.sum_outer(a, b) = r.getFinite("plane moments");
    if (r.get<uint8_t>("plane bounds")) {
      const Eigen::Vector3d lo = r.getVec("plane bounds"), hi = r.getVec("plane bounds");
      mo.bounds = Eigen::AlignedBox3d(lo, hi);
    }
  }
  m.frames = r.get<int32_t>("the frame count");
  const uint32_t poses = r.get<uint32_t>("the trajectory");
  if (poses > payload_bytes / 56) r.fail("implausible trajectory length");
  for (uint32_t i = 0; i < poses; ++i) {
    const Eigen::Vector3d t = r.getVec("the trajectory");
    double q[4];
    for (double& v : q) v = r.getFinite("the trajectory");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(q[0], q[1], q[2], q[3]).normalized().toRotationMatrix();
    T.translation() = t;
    m.trajectory.push_back(T);
  }
  const uint64_t node_count = r.get<uint64_t>("the node count");
  if (node_count > (payload_bytes - r.pos()) / kNodeBytes)
    r.fail("truncated: " + std::to_string(node_count) + " nodes announced");
  if (node_count > 0) {
    auto* root = new SurfaceNode();
    m.tree.adoptRoot(root, 1);
    const uint8_t mask = readNode(r, *root, 0, static_cast<int>(plane_count));
    size_t remaining = node_count - 1;
    readChildren(r, m.tree, root, mask, 0, static_cast<int>(plane_count), remaining);
    if (remaining != 0) r.fail("fewer nodes than the header says");
  }
  if (r.pos() != payload_bytes) r.fail("unread bytes after the tree");
  return map;
}

namespace {

/// A plain OctoMap tree mirroring the SurfaceMap's occupancy, node for node.
class PlainTree : public octomap::OcTree {
 public:
  explicit PlainTree(double res) : octomap::OcTree(res) {}
  void mirror(const mapping_detail::SurfaceOcTree& src) {
    clear();
    if (!src.rootNode()) return;
    root = new octomap::OcTreeNode();
    ++tree_size;
    copy(src, src.rootNode(), root);
  }

 private:
  void copy(const mapping_detail::SurfaceOcTree& src, const SurfaceNode* from,
            octomap::OcTreeNode* to) {
    to->setLogOdds(from->getLogOdds());
    if (!src.nodeHasChildren(from)) return;
    for (unsigned i = 0; i < 8; ++i)
      if (src.nodeChildExists(from, i))
        copy(src, src.getNodeChild(from, i), createNodeChild(to, i));
  }
};

}  // namespace

void SurfaceMap::exportBt(const std::string& path) const {
  PlainTree plain(impl_->tree.getResolution());
  plain.setOccupancyThres(impl_->config.occupancy_threshold);
  plain.mirror(impl_->tree);
  writeFileAtomically(path, [&](const std::string& tmp) { return plain.writeBinary(tmp); });
}

void SurfaceMap::exportPly(const std::string& path) const {
  const std::vector<SurfaceVoxel> voxels = allSurfaceVoxels();
  std::ostringstream header;
  header << "ply\nformat binary_little_endian 1.0\n"
         << "comment ferroclimb SurfaceMap surface voxels, resolution " << resolution() << " m\n"
         << "comment colour = adhesion quality (red 0, yellow 0.5, green 1)\n"
         << "element vertex " << voxels.size() << "\n"
         << "property float x\nproperty float y\nproperty float z\n"
         << "property float nx\nproperty float ny\nproperty float nz\n"
         << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
         << "property float quality\nproperty int plane_id\nproperty uint observations\n"
         << "end_header\n";
  Writer body;
  for (const SurfaceVoxel& v : voxels) {
    for (int i = 0; i < 3; ++i) body.put<float>(static_cast<float>(v.surface_point_world[i]));
    for (int i = 0; i < 3; ++i) body.put<float>(static_cast<float>(v.n_world[i]));
    const double q = std::clamp(v.quality, 0.0, 1.0);
    body.put<uint8_t>(static_cast<uint8_t>(std::lround(255 * std::min(1.0, 2.0 * (1.0 - q)))));
    body.put<uint8_t>(static_cast<uint8_t>(std::lround(255 * std::min(1.0, 2.0 * q))));
    body.put<uint8_t>(0);
    body.put<float>(static_cast<float>(v.quality));
    body.put<int32_t>(v.plane_id);
    body.put<uint32_t>(v.observations);
  }
  const std::string h = header.str();
  writeFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(h.data(), std::streamsize(h.size()));
    out.write(reinterpret_cast<const char*>(body.buf.data()), std::streamsize(body.buf.size()));
    out.close();
    return bool(out);
  });
}

}  // namespace ferroclimb
