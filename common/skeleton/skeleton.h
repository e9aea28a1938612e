// File: skeleton.h
//
// The curve skeleton every Lightbone skeleton extractor returns (the RBF method of Ma et
// al., rbf_skeleton.h, and the Domain Connected Graph of Wu et al., dcg.h): a graph of
// nodes (end points, joints, connection points) joined by edges, each edge carrying the
// polyline it follows through the shape. Plain structs, no CGAL: any module may include it.
#ifndef LIGHTBONE_COMMON_SKELETON_SKELETON_H_
#define LIGHTBONE_COMMON_SKELETON_SKELETON_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace lightbone::skeleton {

// The node kinds of the report: an end point has one edge (a limb's tip), a joint three or
// more (where limbs meet), a connection point exactly two (a point along a limb).
enum class NodeType { kEnd, kJoint, kConnection };

// "end", "joint", "connection".
inline const char* NodeTypeName(NodeType t) {
  switch (t) {
    case NodeType::kEnd: return "end";
    case NodeType::kJoint: return "joint";
    case NodeType::kConnection: return "connection";
  }
  return "connection";
}

struct SkeletonNode {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double radius = 0;  // distance from `position` to the surface (mesh units)
  NodeType type = NodeType::kConnection;
};

// An edge between nodes a and b (indices into Skeleton::nodes). `polyline` runs from
// nodes[a].position to nodes[b].position, both inclusive (at least those two points).
struct SkeletonEdge {
  int a = 0;
  int b = 0;
  std::vector<Eigen::Vector3d> polyline;
};

struct Skeleton {
  std::vector<SkeletonNode> nodes;
  std::vector<SkeletonEdge> edges;
  std::string method;  // "rbf", "dcg", "cgal_mcf", ...
};

// Sets every node's type from its degree in `edges` (1: end, >= 3: joint, else
// connection; an isolated node counts as an end).
inline void AssignNodeTypes(Skeleton* s) {
  std::vector<int> degree(s->nodes.size(), 0);
  for (const SkeletonEdge& e : s->edges) {
    if (e.a >= 0 && e.a < static_cast<int>(degree.size())) ++degree[e.a];
    if (e.b >= 0 && e.b < static_cast<int>(degree.size())) ++degree[e.b];
  }
  for (size_t i = 0; i < s->nodes.size(); ++i) {
    s->nodes[i].type = degree[i] <= 1   ? NodeType::kEnd
                       : degree[i] >= 3 ? NodeType::kJoint
                                        : NodeType::kConnection;
  }
}

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_SKELETON_H_
