// A small CART (Gini) with cost-complexity pruning whose level is chosen by k-fold cross-validation.
// Our own tree rather than cv::ml::DTrees: DTrees refuses CV pruning (setCVFolds > 1 throws in
// OpenCV 4.x) and does not expose the per-node class counts the pruning sequence needs.

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "rgbdhand/error.h"
#include "rgbdhand/gesture_classifier.h"

namespace rgbdhand {
namespace {

struct Grower {
  const std::vector<std::vector<double>>& x;
  const std::vector<int>& y;
  int classes;
  const TreeParams& params;
  std::vector<TreeNode> nodes;

  int Grow(std::vector<int>& idx, int depth) {
    TreeNode node;
    node.counts.assign(classes, 0.0);
    for (int i : idx) node.counts[y[i]] += 1;
    node.label = static_cast<int>(std::max_element(node.counts.begin(), node.counts.end()) - node.counts.begin());
    const int id = static_cast<int>(nodes.size());
    nodes.push_back(node);
    const double n = double(idx.size());
    const bool pure = node.counts[node.label] == n;
    if (pure || depth >= params.max_depth || static_cast<int>(idx.size()) < params.min_samples_split) return id;
    const int features = static_cast<int>(x[idx[0]].size());
    double best_gain = 1e-12, best_thr = 0;
    int best_f = -1;
    double parent = 1;
    for (double c : node.counts) parent -= (c / n) * (c / n);
    std::vector<int> order = idx;
    std::vector<double> left(classes), right(classes);
    for (int f = 0; f < features; ++f) {
      std::sort(order.begin(), order.end(), [&](int a, int b) { return x[a][f] < x[b][f]; });
      std::fill(left.begin(), left.end(), 0.0);
      right = node.counts;
      for (size_t k = 0; k + 1 < order.size(); ++k) {
        left[y[order[k]]] += 1;
        right[y[order[k]]] -= 1;
        const double a = x[order[k]][f], b = x[order[k + 1]][f];
        if (!(b > a)) continue;
        const double nl = double(k + 1), nr = n - nl;
        double gl = 1, gr = 1;
        for (int c = 0; c < classes; ++c) gl -= (left[c] / nl) * (left[c] / nl), gr -= (right[c] / nr) * (right[c] / nr);
        const double gain = parent - (nl * gl + nr * gr) / n;
        if (gain > best_gain) best_gain = gain, best_f = f, best_thr = 0.5 * (a + b);
      }
    }
    if (best_f < 0) return id;
    std::vector<int> li, ri;
    for (int i : idx) (x[i][best_f] <= best_thr ? li : ri).push_back(i);
    nodes[id].feature = best_f;
    nodes[id].threshold = best_thr;
    const int l = Grow(li, depth + 1);
    const int r = Grow(ri, depth + 1);
    nodes[id].left = l;
    nodes[id].right = r;
    return id;
  }
};

double NodeError(const TreeNode& n) {
  double total = 0, best = 0;
  for (double c : n.counts) total += c, best = std::max(best, c);
  return total - best;
}

// Sum of leaf errors and leaf count of the subtree at `id`.
void Subtree(const std::vector<TreeNode>& t, int id, double& err, int& leaves) {
  if (t[id].feature < 0) {
    err += NodeError(t[id]);
    ++leaves;
    return;
  }
  Subtree(t, t[id].left, err, leaves);
  Subtree(t, t[id].right, err, leaves);
}

int Leaves(const std::vector<TreeNode>& t) {
  double e = 0;
  int l = 0;
  Subtree(t, 0, e, l);
  return l;
}

// Index of the tree of `seq` for level `alpha` (the last one whose alpha <= alpha).
int TreeAt(const PruningSequence& seq, double alpha) {
  int k = 0;
  for (size_t i = 0; i < seq.alphas.size(); ++i) {
    if (seq.alphas[i] <= alpha + 1e-15) k = static_cast<int>(i);
  }
  return k;
}

}  // namespace

int PredictTree(const std::vector<TreeNode>& tree, const std::vector<double>& x) {
  int id = 0;
  while (tree[id].feature >= 0) id = x[tree[id].feature] <= tree[id].threshold ? tree[id].left : tree[id].right;
  return id;
}

PruningSequence GrowAndPruneTree(const std::vector<std::vector<double>>& x, const std::vector<int>& y, int classes,
                                 const TreeParams& params) {
  if (x.empty() || x.size() != y.size()) throw InvalidArgument("GrowAndPruneTree: x and y must be non-empty and of one length");
  Grower g{x, y, classes, params, {}};
  std::vector<int> idx(x.size());
  std::iota(idx.begin(), idx.end(), 0);
  g.Grow(idx, 0);
  PruningSequence seq;
  std::vector<TreeNode> t = g.nodes;
  // Weakest-link pruning (Breiman et al. 1984): alpha is in misclassified samples / N per leaf removed.
  const double n = double(x.size());
  seq.alphas.push_back(0);
  seq.trees.push_back(t);
  while (t[0].feature >= 0) {
    double best = std::numeric_limits<double>::infinity();
    std::vector<int> reach = {0};
    while (!reach.empty()) {
      const int id = reach.back();
      reach.pop_back();
      if (t[id].feature < 0) continue;
      double err = 0;
      int leaves = 0;
      Subtree(t, id, err, leaves);
      best = std::min(best, (NodeError(t[id]) - err) / n / std::max(1, leaves - 1));
      reach.push_back(t[id].left);
      reach.push_back(t[id].right);
    }
    // Prune every reachable internal node at the weakest level (walk from the root).
    std::vector<int> stack = {0};
    while (!stack.empty()) {
      const int id = stack.back();
      stack.pop_back();
      if (t[id].feature < 0) continue;
      double err = 0;
      int leaves = 0;
      Subtree(t, id, err, leaves);
      const double gi = (NodeError(t[id]) - err) / n / std::max(1, leaves - 1);
      if (gi <= best + 1e-12) {
        t[id].feature = -1;
        continue;
      }
      stack.push_back(t[id].left);
      stack.push_back(t[id].right);
    }
    seq.alphas.push_back(std::max(best, seq.alphas.back()));
    seq.trees.push_back(t);
  }
  return seq;
}

PrunedTree TrainPrunedTree(const std::vector<std::vector<double>>& x, const std::vector<int>& y, int classes,
                           const TreeParams& params, uint64_t seed) {
  const PruningSequence full = GrowAndPruneTree(x, y, classes, params);
  const int k_levels = static_cast<int>(full.alphas.size());
  // Representative level of each interval [alpha_k, alpha_k+1): the geometric mean.
  std::vector<double> beta(k_levels);
  for (int k = 0; k < k_levels; ++k) {
    beta[k] = k + 1 < k_levels ? std::sqrt(std::max(0.0, full.alphas[k] * full.alphas[k + 1])) : full.alphas[k] * 2 + 1;
  }
  std::vector<std::string> labels(y.size());
  for (size_t i = 0; i < y.size(); ++i) labels[i] = std::to_string(y[i]);
  const int folds = std::min<int>(params.cv_folds, static_cast<int>(y.size()));
  const std::vector<int> fold = StratifiedFolds(labels, std::max(2, folds), seed);
  std::vector<std::vector<double>> errors(k_levels, std::vector<double>(y.size(), 0.0));
  for (int f = 0; f < std::max(2, folds); ++f) {
    std::vector<std::vector<double>> xt;
    std::vector<int> yt, test;
    for (size_t i = 0; i < y.size(); ++i) {
      if (fold[i] == f) test.push_back(static_cast<int>(i));
      else xt.push_back(x[i]), yt.push_back(y[i]);
    }
    if (xt.empty() || test.empty()) continue;
    const PruningSequence seq = GrowAndPruneTree(xt, yt, classes, params);
    for (int k = 0; k < k_levels; ++k) {
      const std::vector<TreeNode>& t = seq.trees[TreeAt(seq, beta[k])];
      for (int i : test) errors[k][i] = t[PredictTree(t, x[i])].label != y[i] ? 1.0 : 0.0;
    }
  }
  const double n = double(y.size());
  std::vector<double> mean(k_levels);
  int best = 0;
  for (int k = 0; k < k_levels; ++k) {
    mean[k] = std::accumulate(errors[k].begin(), errors[k].end(), 0.0) / n;
    if (mean[k] < mean[best]) best = k;
  }
  int chosen = best;
  if (params.one_se_rule) {
    const double se = std::sqrt(mean[best] * (1 - mean[best]) / n);
    for (int k = k_levels - 1; k > best; --k) {
      if (mean[k] <= mean[best] + se) {
        chosen = k;
        break;
      }
    }
  }
  PrunedTree out;
  out.nodes = full.trees[chosen];
  out.alpha = full.alphas[chosen];
  out.leaves = Leaves(out.nodes);
  out.cv_error = mean[chosen];
  return out;
}

std::vector<int> StratifiedFolds(const std::vector<std::string>& labels, int folds, uint64_t seed) {
  if (folds < 2) throw InvalidArgument("StratifiedFolds: folds must be >= 2 (got " + std::to_string(folds) + ")");
  std::vector<std::string> distinct = labels;
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  std::vector<int> out(labels.size(), 0);
  std::mt19937_64 rng(seed);
  int offset = 0;
  for (const std::string& l : distinct) {
    std::vector<int> idx;
    for (size_t i = 0; i < labels.size(); ++i) {
      if (labels[i] == l) idx.push_back(static_cast<int>(i));
    }
    // Fisher-Yates with our own draws (std::shuffle's use of the engine is implementation-defined).
    for (size_t i = idx.size(); i > 1; --i) std::swap(idx[i - 1], idx[rng() % i]);
    for (size_t i = 0; i < idx.size(); ++i) out[idx[i]] = static_cast<int>((i + offset) % folds);
    offset += static_cast<int>(idx.size());
  }
  return out;
}

}  // namespace rgbdhand
