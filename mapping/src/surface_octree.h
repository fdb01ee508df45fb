#pragma once
// The OctoMap tree behind SurfaceMap: an occupancy octree whose nodes also carry the surface
// attributes (normal, map plane id, adhesion quality, observation count, sub-voxel surface point),
// built the way OctoMap's ColorOcTree is (an OcTreeNode subclass and an OccupancyOcTreeBase over
// it), plus a batch update that applies one frame's hits and free cells in a single Morton-ordered
// descent instead of one root-to-leaf walk per voxel. Private to mapping: OctoMap stays out of the
// public headers.

#include <octomap/OcTreeNode.h>
#include <octomap/OccupancyOcTreeBase.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace ferroclimb::mapping_detail {

/// A key (OcTreeKey) as a 48-bit Morton code. Bit b of the x, y and z keys goes to bits 3b, 3b+1
/// and 3b+2, which is OctoMap's child numbering (computeChildIdx): sorting codes visits the tree
/// depth first in child order, and a cell at depth d owns the code range [code, code + 8^(16-d)).
inline uint64_t spreadBits16(uint64_t v) {
  v &= 0xFFFF;
  v = (v | (v << 16)) & 0x0000FF0000FFull;
  v = (v | (v << 8)) & 0x00F00F00F00Full;
  v = (v | (v << 4)) & 0x0C30C30C30C3ull;
  v = (v | (v << 2)) & 0x249249249249ull;
  return v;
}
inline uint64_t compactBits16(uint64_t v) {
  v &= 0x249249249249ull;
  v = (v | (v >> 2)) & 0x0C30C30C30C3ull;
  v = (v | (v >> 4)) & 0x00F00F00F00Full;
  v = (v | (v >> 8)) & 0x0000FF0000FFull;
  v = (v | (v >> 16)) & 0xFFFF;
  return v;
}
inline uint64_t mortonCode(const octomap::OcTreeKey& key) {
  return spreadBits16(key[0]) | (spreadBits16(key[1]) << 1) | (spreadBits16(key[2]) << 2);
}
inline octomap::OcTreeKey keyFromMorton(uint64_t code) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(compactBits16(code)),
                            static_cast<octomap::key_type>(compactBits16(code >> 1)),
                            static_cast<octomap::key_type>(compactBits16(code >> 2)));
}

/// What one frame (or one scene sample set) says about a surface voxel.
struct SurfaceObservation {
  int32_t plane_id = -1;  ///< map plane id, -1 for a point without a plane
  bool has_normal = false;
  float n_world[3] = {0.f, 0.f, 0.f};
  float quality = 0.f;
  float offset[3] = {0.f, 0.f, 0.f};  ///< mean surface point - voxel centre, m
};

/// Occupancy (log-odds, from OcTreeNode) plus the surface attributes. Inner nodes carry the maximum
/// log-odds of their children (OctoMap's convention), so a subtree whose root is below the
/// occupancy threshold holds no occupied voxel; their surface attributes are unused.
class SurfaceNode : public octomap::OcTreeNode {
 public:
  friend class SurfaceOcTree;

  SurfaceNode() : OcTreeNode() {}
  SurfaceNode(const SurfaceNode& rhs) = default;

  bool operator==(const SurfaceNode& rhs) const {
    return value == rhs.value && sameAttributes(rhs);
  }
  bool sameAttributes(const SurfaceNode& rhs) const {
    return observations == rhs.observations && plane_id == rhs.plane_id && support == rhs.support &&
           quality == rhs.quality && n[0] == rhs.n[0] && n[1] == rhs.n[1] && n[2] == rhs.n[2] &&
           offset[0] == rhs.offset[0] && offset[1] == rhs.offset[1] && offset[2] == rhs.offset[2];
  }
  void copyData(const SurfaceNode& from) {
    OcTreeNode::copyData(from);
    n[0] = from.n[0];
    n[1] = from.n[1];
    n[2] = from.n[2];
    quality = from.quality;
    plane_id = from.plane_id;
    observations = from.observations;
    support = from.support;
    offset[0] = from.offset[0];
    offset[1] = from.offset[1];
    offset[2] = from.offset[2];
  }
  bool hasSurface() const { return observations > 0; }
  bool hasNormal() const { return n[0] != 0.f || n[1] != 0.f || n[2] != 0.f; }
  void clearSurface() {
    n[0] = n[1] = n[2] = 0.f;
    quality = 0.f;
    plane_id = -1;
    observations = 0;
    support = 0;
    offset[0] = offset[1] = offset[2] = 0;
  }

  float n[3] = {0.f, 0.f, 0.f};  ///< unit surface normal (world, out of the steel); 0 if unknown
  float quality = 0.f;           ///< adhesion quality 0..1
  int32_t plane_id = -1;         ///< map plane id, -1 none
  uint32_t observations = 0;     ///< frames (or scene samples) that saw a surface here
  /// Support of the current (plane_id, normal) hypothesis: frames that agreed minus frames that
  /// disagreed (a one-counter majority vote), also the weight of the running means.
  uint16_t support = 0;
  /// Mean observed surface point relative to the voxel centre, in resolution / 254 units.
  int8_t offset[3] = {0, 0, 0};
};

/// One update of a batch: a voxel (depth 16) that was hit, or a cell at any depth seen free.
struct BatchUpdate {
  uint64_t code = 0;   ///< Morton code of the cell's minimum key (low bits zero below its depth)
  uint8_t depth = 16;  ///< 16 = leaf voxel
  float log_odds = 0.f;
  const SurfaceObservation* observation = nullptr;  ///< hits only
};

class SurfaceOcTree : public octomap::OccupancyOcTreeBase<SurfaceNode> {
 public:
  explicit SurfaceOcTree(double resolution)
      : octomap::OccupancyOcTreeBase<SurfaceNode>(resolution) {}
  SurfaceOcTree* create() const override { return new SurfaceOcTree(resolution); }
  std::string getTreeType() const override { return "FerroclimbSurfaceOcTree"; }

  /// Weight cap of the running means of normal, quality and surface point, so that a voxel keeps
  /// following its surface when the estimate improves (a camera coming closer).
  static constexpr uint16_t kMaxMeanWeight = 64;

  /// Applies `updates` (sorted by code, pairwise disjoint cells) in one depth-first descent. Inner
  /// occupancy is updated and identical children are pruned on the way back up, so the tree is
  /// consistent afterwards (no updateInnerOccupancy() needed). A free cell with finer nodes below
  /// applies the miss to every leaf under it and creates its unknown parts as free leaves.
  void applyBatch(const std::vector<BatchUpdate>& updates) {
    if (updates.empty()) return;
    bool created = false;
    if (root == nullptr) {
      root = new SurfaceNode();
      ++tree_size;
      created = true;
    }
    applyRange(root, 0, created, updates.data(), updates.data() + updates.size());
    size_changed = true;
  }

  /// Deepest existing node containing `key`, and its depth; nullptr if that space is unknown.
  const SurfaceNode* findNode(const octomap::OcTreeKey& key, unsigned* depth_out) const {
    const SurfaceNode* node = root;
    if (node == nullptr) return nullptr;
    unsigned depth = 0;
    while (depth < tree_depth) {
      if (!nodeHasChildren(node)) break;
      const unsigned pos = octomap::computeChildIdx(key, static_cast<int>(tree_depth - 1 - depth));
      if (!nodeChildExists(node, pos)) return nullptr;
      node = getNodeChild(node, pos);
      ++depth;
    }
    if (depth_out) *depth_out = depth;
    return node;
  }
  SurfaceNode* findNode(const octomap::OcTreeKey& key, unsigned* depth_out) {
    return const_cast<SurfaceNode*>(
        static_cast<const SurfaceOcTree*>(this)->findNode(key, depth_out));
  }

  float occupancyThresholdLog() const { return occ_prob_thres_log; }
  float clampingMinLog() const { return clamping_thres_min; }
  float clampingMaxLog() const { return clamping_thres_max; }
  SurfaceNode* rootNode() const { return root; }
  /// Installs a root node built elsewhere (loading); the tree must be empty.
  void adoptRoot(SurfaceNode* node, size_t node_count) {
    clear();
    root = node;
    tree_size = node_count;
    size_changed = true;
  }
  /// Calls f(node, key_min, depth) for every node of the tree, parents before children.
  template <typename F>
  void forEachNode(F&& f) const {
    if (root) visit(root, octomap::OcTreeKey(0, 0, 0), 0, f);
  }
  template <typename F>
  void forEachNodeMutable(F&& f) {
    if (root) visitMutable(root, octomap::OcTreeKey(0, 0, 0), 0, f);
  }

  /// Applies one observation to a leaf's attributes (also used when building from a scene).
  static void observe(SurfaceNode& node, const SurfaceObservation& obs, double resolution) {
    if (node.observations < UINT32_MAX) ++node.observations;
    bool blend = false;
    if (obs.plane_id >= 0) {
      if (node.plane_id == obs.plane_id) {
        blend = true;
      } else if (node.plane_id < 0 || node.support == 0) {
        // A plane beats a local fit, and an empty hypothesis takes any plane.
        node.plane_id = obs.plane_id;
        node.support = 0;
        blend = true;
      } else if (--node.support == 0) {
        node.plane_id = obs.plane_id;
        blend = true;
      }
    } else if (node.plane_id < 0) {
      blend = true;  // local fits only shape voxels that no plane claims
    }
    if (!blend) return;
    const float w = static_cast<float>(std::min<uint16_t>(node.support, kMaxMeanWeight));
    if (obs.has_normal) {
      // Callers orient every normal toward the sensor (out of the steel), so means need no flip.
      float m[3];
      for (int i = 0; i < 3; ++i) m[i] = node.n[i] * w + obs.n_world[i];
      const float len = std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]);
      if (len > 1e-6f)
        for (int i = 0; i < 3; ++i) node.n[i] = m[i] / len;
    }
    node.quality = (node.quality * w + obs.quality) / (w + 1.f);
    const float scale = static_cast<float>(254.0 / resolution);
    for (int i = 0; i < 3; ++i) {
      const float old = node.offset[i] / scale;
      const float mean = (old * w + obs.offset[i]) / (w + 1.f);
      node.offset[i] = static_cast<int8_t>(std::clamp(std::lround(mean * scale), -127l, 127l));
    }
    if (node.support < UINT16_MAX) ++node.support;
  }

 private:
  void applyRange(SurfaceNode* node, unsigned depth, bool just_created, const BatchUpdate* b,
                  const BatchUpdate* e) {
    if (b->depth == depth) {
      // Updates are disjoint, so the cell of an update at this depth is the only one here.
      applyWhole(node, depth, just_created, *b);
      return;
    }
    if (!nodeHasChildren(node) && !just_created) expandNode(node);  // split a pruned leaf
    const int shift = 3 * static_cast<int>(tree_depth - 1 - depth);
    const BatchUpdate* it = b;
    while (it != e) {
      const unsigned idx = static_cast<unsigned>((it->code >> shift) & 7u);
      const BatchUpdate* end = it + 1;
      while (end != e && ((end->code >> shift) & 7u) == idx) ++end;
      bool created = false;
      if (!nodeChildExists(node, idx)) {
        createNodeChild(node, idx);
        created = true;
      }
      applyRange(getNodeChild(node, idx), depth + 1, created, it, end);
      it = end;
    }
    if (!pruneNode(node)) node->updateOccupancyChildren();
  }

  void applyWhole(SurfaceNode* node, unsigned depth, bool just_created, const BatchUpdate& u) {
    if (nodeHasChildren(node)) {
      for (unsigned i = 0; i < 8; ++i) {
        bool created = false;
        if (!nodeChildExists(node, i)) {
          createNodeChild(node, i);
          created = true;
        }
        applyWhole(getNodeChild(node, i), depth + 1, created, u);
      }
      if (!pruneNode(node)) node->updateOccupancyChildren();
      return;
    }
    updateNodeLogOdds(node, u.log_odds);
    if (u.observation) {
      observe(*node, *u.observation, resolution);
    } else if (node->hasSurface() && node->getLogOdds() <= clamping_thres_min) {
      // Confidently free: forget the surface so that free siblings can be pruned together.
      node->clearSurface();
    }
    (void)just_created;
  }

  template <typename F>
  void visit(const SurfaceNode* node, const octomap::OcTreeKey& key_min, unsigned depth,
             F& f) const {
    f(*node, key_min, depth);
    if (!nodeHasChildren(node)) return;
    const unsigned half = 1u << (tree_depth - depth - 1);
    for (unsigned i = 0; i < 8; ++i) {
      if (!nodeChildExists(node, i)) continue;
      octomap::OcTreeKey child = key_min;
      if (i & 1) child[0] += half;
      if (i & 2) child[1] += half;
      if (i & 4) child[2] += half;
      visit(getNodeChild(node, i), child, depth + 1, f);
    }
  }
  template <typename F>
  void visitMutable(SurfaceNode* node, const octomap::OcTreeKey& key_min, unsigned depth, F& f) {
    f(*node, key_min, depth);
    if (!nodeHasChildren(node)) return;
    const unsigned half = 1u << (tree_depth - depth - 1);
    for (unsigned i = 0; i < 8; ++i) {
      if (!nodeChildExists(node, i)) continue;
      octomap::OcTreeKey child = key_min;
      if (i & 1) child[0] += half;
      if (i & 2) child[1] += half;
      if (i & 4) child[2] += half;
      visitMutable(getNodeChild(node, i), child, depth + 1, f);
    }
  }
};

}  // namespace ferroclimb::mapping_detail
