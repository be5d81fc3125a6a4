// Classifiers, the pruned tree, model files and the gesture CLI (issue 6).

#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "gesture_test_support.h"
#include "rgbdhand/error.h"
#include "rgbdhand/gesture_classifier.h"
#include "rgbdhand/gesture_model_io.h"
#include "support/cli_runner.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using test::DesignedHand;
using test::MakeDesignedHand;

// A tiny training set: designed hands with 1, 2 or 3 fingers ("one", "two", "three"), jittered.
struct TinySet {
  std::vector<GestureInput> inputs;
  std::vector<std::string> labels;
};

TinySet MakeTinySet(uint64_t seed, int per_class) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-6, 6), rot(-15, 15), len(85, 100);
  const std::vector<std::pair<std::string, std::vector<double>>> classes = {
      {"one", {95}}, {"two", {110, 70}}, {"three", {130, 95, 60}}};
  TinySet set;
  for (int k = 0; k < per_class; ++k) {
    for (const auto& [label, angles] : classes) {
      DesignedHand d;
      for (double a : angles) d.finger_angles_deg.push_back(a + jitter(rng));
      d.rotation_deg = rot(rng);
      d.finger_length_px = len(rng);
      GestureInput in;
      in.hand = MakeDesignedHand(d);
      set.inputs.push_back(in);
      set.labels.push_back(label);
    }
  }
  return set;
}

class GestureClassifierRoundTrip : public ::testing::TestWithParam<GestureClassifierKind> {};

TEST_P(GestureClassifierRoundTrip, TrainSaveLoadPredict) {
  GestureClassifierParams params;
  params.kind = GetParam();
  params.tree.cv_folds = 3;
  const TinySet train = MakeTinySet(1, 8), test = MakeTinySet(2, 4);
  std::vector<GestureFeatures> feats;
  for (const GestureInput& in : train.inputs) feats.push_back(ComputeGestureFeatures(in, params));
  const GestureModel model = TrainGestureClassifier(feats, train.labels, params);
  EXPECT_EQ(model.labels, (std::vector<std::string>{"one", "three", "two"}));
  const GestureClassifier a(model);
  test::TempDir dir("gesture_model");
  SaveGestureModel(dir / "model.yml", model);
  const GestureClassifier b(LoadGestureModel(dir / "model.yml"));
  int correct = 0;
  for (size_t i = 0; i < test.inputs.size(); ++i) {
    const GesturePrediction pa = a.Predict(test.inputs[i]);
    const GesturePrediction pb = b.Predict(test.inputs[i]);
    EXPECT_EQ(pa.label, pb.label);
    EXPECT_NEAR(pa.confidence, pb.confidence, 1e-6);
    EXPECT_GE(pa.confidence, 0.0);
    EXPECT_LE(pa.confidence, 1.0);
    correct += pa.label == test.labels[i];
  }
  // The three classes differ in finger count: every method should separate them.
  EXPECT_GE(correct, int(test.inputs.size()) - 1) << ToString(params.kind);
}

INSTANTIATE_TEST_SUITE_P(GestureKinds, GestureClassifierRoundTrip,
                         ::testing::Values(GestureClassifierKind::kFemd, GestureClassifierKind::kTree,
                                           GestureClassifierKind::kSvm),
                         [](const ::testing::TestParamInfo<GestureClassifierKind>& kind) { return ToString(kind.param); });

// Issue 6: with align_axis the svm's crops are rotated so the hand axis points up, so a model
// trained on near-upright hands classifies the same shapes turned upside down (the synthetic
// sequences hold a hand at any in-plane rotation).
TEST(GestureClassifierSvm, Regression_6_AlignedCropsCarryOverToOtherRotations) {
  const TinySet train = MakeTinySet(3, 8);
  TinySet test = MakeTinySet(4, 4);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> turn(150, 210);
  // Rebuild the test hands turned by 150..210 degrees (same shapes, seeds as MakeTinySet draws them).
  {
    std::mt19937_64 r2(4);
    std::uniform_real_distribution<double> jitter(-6, 6), rot(-15, 15), len(85, 100);
    const std::vector<std::vector<double>> classes = {{95}, {110, 70}, {130, 95, 60}};
    test.inputs.clear();
    for (int k = 0; k < 4; ++k) {
      for (const auto& angles : classes) {
        DesignedHand d;
        for (double a : angles) d.finger_angles_deg.push_back(a + jitter(r2));
        d.rotation_deg = rot(r2) + turn(rng);
        d.finger_length_px = len(r2);
        GestureInput in;
        in.hand = MakeDesignedHand(d);
        test.inputs.push_back(in);
      }
    }
  }
  auto accuracy = [&](bool align) {
    GestureClassifierParams params;
    params.kind = GestureClassifierKind::kSvm;
    params.svm.align_axis = align;
    params.svm.curve_weight = 0;  // the curve is rotation-free already; test the crops alone
    std::vector<GestureFeatures> feats;
    for (const GestureInput& in : train.inputs) feats.push_back(ComputeGestureFeatures(in, params));
    const GestureClassifier clf(TrainGestureClassifier(feats, train.labels, params));
    int correct = 0;
    for (size_t i = 0; i < test.inputs.size(); ++i) correct += clf.Predict(test.inputs[i]).label == test.labels[i];
    return correct;
  };
  const int n = static_cast<int>(test.inputs.size());
  EXPECT_GE(accuracy(true), n - 1);
  EXPECT_LT(accuracy(false), n - 1);  // upright crops do not carry over
}

TEST(GestureClassifierTrain, RejectsBadInput) {
  GestureClassifierParams params;
  params.kind = GestureClassifierKind::kFemd;
  EXPECT_THROW(TrainGestureClassifier({}, {}, params), InvalidArgument);
  EXPECT_THROW(TrainGestureClassifier({GestureFeatures{}, GestureFeatures{}}, {"a", "a"}, params), InvalidArgument);
  params.svm.crop_px = 50;
  EXPECT_THROW(TrainGestureClassifier({GestureFeatures{}, GestureFeatures{}}, {"a", "b"}, params), InvalidArgument);
}

TEST(GestureTree, CrossValidatedPruningShrinksANoisyTree) {
  // Label = (x0 > 0), with 20 % of the labels flipped: the full tree memorises the noise, the pruned
  // tree should be close to the one true split.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<std::vector<double>> x;
  std::vector<int> y;
  for (int i = 0; i < 300; ++i) {
    x.push_back({n(rng), n(rng), n(rng)});
    y.push_back((x.back()[0] > 0) != (u(rng) < 0.2) ? 1 : 0);
  }
  const TreeParams params;
  const PruningSequence seq = GrowAndPruneTree(x, y, 2, params);
  ASSERT_GE(seq.trees.size(), 2u);
  EXPECT_TRUE(std::is_sorted(seq.alphas.begin(), seq.alphas.end()));
  EXPECT_EQ(seq.trees.back()[0].feature, -1);  // the last is the root alone
  const PrunedTree t = TrainPrunedTree(x, y, 2, params, 1);
  int full_leaves = 0;
  for (const TreeNode& node : seq.trees[0]) full_leaves += node.feature < 0;
  EXPECT_LT(t.leaves, full_leaves / 4);
  EXPECT_GE(t.leaves, 2);
  // The pruned tree generalises: fresh samples from the clean rule.
  int correct = 0;
  for (int i = 0; i < 500; ++i) {
    const std::vector<double> s = {n(rng), n(rng), n(rng)};
    correct += t.nodes[PredictTree(t.nodes, s)].label == (s[0] > 0 ? 1 : 0);
  }
  EXPECT_GT(correct, 450);
  // Deterministic.
  const PrunedTree again = TrainPrunedTree(x, y, 2, params, 1);
  EXPECT_EQ(again.leaves, t.leaves);
  EXPECT_DOUBLE_EQ(again.alpha, t.alpha);
}

TEST(GestureFolds, StratifiedAndDeterministic) {
  std::vector<std::string> labels;
  for (int i = 0; i < 50; ++i) labels.push_back(i % 2 ? "a" : "b");
  const std::vector<int> f = StratifiedFolds(labels, 5, 9);
  EXPECT_EQ(f, StratifiedFolds(labels, 5, 9));
  for (int k = 0; k < 5; ++k) {
    int a = 0, b = 0;
    for (size_t i = 0; i < labels.size(); ++i) {
      if (f[i] == k) (labels[i] == "a" ? a : b)++;
    }
    EXPECT_EQ(a, 5);
    EXPECT_EQ(b, 5);
  }
  EXPECT_THROW(StratifiedFolds(labels, 1, 0), InvalidArgument);
}

// Issue 6: the wide-split and touching-finger params are stored; a file written before them (no
// split_wide or block_ratio key) loads with them off, as it was trained.
TEST(GestureModelIo, Regression_6_WideSplitParamsRoundTripAndOldFilesKeepItOff) {
  GestureClassifierParams params;
  params.kind = GestureClassifierKind::kFemd;
  params.fingers.split_wide = true;
  params.fingers.finger_width = 0.5;
  params.fingers.block_ratio = 0.7;
  params.fingers.notch_depth = 0.07;
  params.fingers.finger_width_m = 0.02;
  const TinySet train = MakeTinySet(1, 3);
  std::vector<GestureFeatures> feats;
  for (const GestureInput& in : train.inputs) feats.push_back(ComputeGestureFeatures(in, params));
  test::TempDir dir("gesture_model_split");
  SaveGestureModel(dir / "model.yml", TrainGestureClassifier(feats, train.labels, params));
  const GestureModel loaded = LoadGestureModel(dir / "model.yml");
  EXPECT_TRUE(loaded.params.fingers.split_wide);
  EXPECT_DOUBLE_EQ(loaded.params.fingers.finger_width, 0.5);
  EXPECT_DOUBLE_EQ(loaded.params.fingers.block_ratio, 0.7);
  EXPECT_DOUBLE_EQ(loaded.params.fingers.notch_depth, 0.07);
  EXPECT_DOUBLE_EQ(loaded.params.fingers.finger_width_m, 0.02);
  std::ifstream in(dir / "model.yml");
  std::string text, line;
  while (std::getline(in, line)) {
    if (line.find("split_wide") == std::string::npos && line.find("block_ratio") == std::string::npos) text += line + "\n";
  }
  std::ofstream(dir / "old.yml") << text;
  const GestureModel old = LoadGestureModel(dir / "old.yml");
  EXPECT_FALSE(old.params.fingers.split_wide);
  EXPECT_EQ(old.params.fingers.block_ratio, 0.0);
}

TEST(GestureModelIo, MissingOrForeignFileFailsWithItsName) {
  test::TempDir dir("gesture_model_io");
  EXPECT_THROW(LoadGestureModel(dir / "none.yml"), IoError);
  std::ofstream(dir / "other.yml") << "%YAML:1.0\n---\nformat: something-else\n";
  try {
    LoadGestureModel(dir / "other.yml");
    FAIL() << "no exception";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("other.yml"), std::string::npos) << e.what();
  }
}

// A crop manifest written into a temp folder: designed silhouettes, two classes.
void WriteCropManifest(const test::TempDir& dir, bool with_missing) {
  std::ofstream m(dir / "manifest.csv");
  m << "id,subject,label,color,depth,hand_crop,depth_unit_m\n";
  const TinySet set = MakeTinySet(3, 4);
  for (size_t i = 0; i < set.inputs.size(); ++i) {
    const std::string name = "crop" + std::to_string(i) + ".png";
    cv::imwrite((dir / name).string(), set.inputs[i].hand.mask);
    m << "s" << i << ",A," << set.labels[i] << ",,," << name << ",relative\n";
  }
  if (with_missing) m << "missing1,A,one,,,no_such_crop.png,relative\n";
}

TEST(GestureCli, MissingFileInManifestIsNamed) {
  test::TempDir dir("gesture_cli_missing");
  WriteCropManifest(dir, true);
  const test::CliResult r = test::RunCli("train gestures --manifest " + test::ShellQuote(dir / "manifest.csv") +
                                         " --classifier femd --input hand_crop --out " + test::ShellQuote(dir / "m.yml"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("no_such_crop.png"), std::string::npos) << r.out;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.yml"));
}

// `eval fingertips --dump DIR` makes its folder before rendering (it used to fail only at the first
// picture, after minutes of work), and a folder that cannot be made is an error at once.
TEST(GestureCli, FingertipsDumpFolderIsMadeFirst) {
  test::TempDir dir("gesture_cli_dump");
  const std::filesystem::path blocker = dir / "file";
  std::ofstream(blocker) << "x";
  const test::CliResult bad = test::RunCli("--quiet eval fingertips --frames 2 --train-frames 0 --dump " +
                                           test::ShellQuote(blocker / "sub"));
  EXPECT_EQ(bad.code, 3) << bad.out;
  EXPECT_NE(bad.out.find("--dump: cannot make the folder"), std::string::npos) << bad.out;
  const test::CliResult ok = test::RunCli("--quiet eval fingertips --frames 2 --train-frames 0 --dump " +
                                          test::ShellQuote(dir / "new" / "dump"));
  EXPECT_EQ(ok.code, 0) << ok.out;
  EXPECT_TRUE(std::filesystem::is_directory(dir / "new" / "dump"));
}

// `eval fingertips --train-frames 0 --json ARGS`: its JSON object (the run must succeed).
nlohmann::json RunTipsJson(const std::string& args) {
  const test::CliResult r = test::RunCli("--quiet eval fingertips --train-frames 0 --json " + args);
  EXPECT_EQ(r.code, 0) << r.out;
  return nlohmann::json::parse(r.out.substr(r.out.find('{')));
}

// `eval fingertips --test-sequences N` takes its frames from N sequences, seeds --seed, +1, ...
// (one sequence draws one hand pose): 6 frames of 3 sequences are the hands of 2 frames of each.
TEST(GestureCli, FingertipsTestSequencesSplitTheFramesOverSeeds) {
  const auto Run = RunTipsJson;
  const nlohmann::json all = Run("--frames 6 --test-sequences 3 --seed 40");
  EXPECT_EQ(all["test_sequences"].get<int>(), 3);
  int hands = 0, skipped = 0;
  for (int seed = 40; seed < 43; ++seed) {
    const nlohmann::json one = Run("--frames 2 --test-sequences 1 --seed " + std::to_string(seed));
    hands += one["hands"].get<int>();
    skipped += one["skipped"].get<int>();
  }
  EXPECT_GT(hands, 0);
  EXPECT_EQ(all["hands"].get<int>(), hands);
  EXPECT_EQ(all["skipped"].get<int>(), skipped);
}

// Issue 6: hands nearer than the Kinect v2's range (wrist at 0.3..0.4 m: no depth readings) are left
// out of `eval fingertips` as not seen, rather than evaluated from their ground-truth silhouettes
// (their tips had no metres and counted as false ones); hands in range are not.
TEST(GestureCli, FingertipsLeaveOutHandsTheSensorDoesNotSee) {
  const auto Run = [](const std::string& args) { return RunTipsJson("--frames 3 --test-sequences 1 " + args); };
  const nlohmann::json near = Run("--seed 3 --min-depth 0.3 --max-depth 0.35");
  EXPECT_EQ(near["hands"].get<int>(), 0);
  EXPECT_GT(near["skipped_unseen"].get<int>(), 0);
  EXPECT_EQ(near["tip_precision"].get<double>(), 0.0);
  const nlohmann::json in_range = Run("--seed 3 --min-depth 0.7 --max-depth 0.8");
  EXPECT_GT(in_range["hands"].get<int>(), 0);
  EXPECT_EQ(in_range["skipped_unseen"].get<int>(), 0);
  EXPECT_TRUE(in_range.contains("tips_clipped") && in_range.contains("tips_at_unobservable"));
}

// `curve --crop` on a designed silhouette writes the curve and finds its fingers; a crop too small
// to hold a hand (1x1, 1x3) is "no hand found" with exit code 1, not an OpenCV assertion from the
// forearm-side search, whose 2 px bands did not fit in it.
TEST(GestureCli, CurveOfACropAndOfACropTooSmall) {
  test::TempDir dir("gesture_cli_curve");
  test::DesignedHand d;
  d.finger_angles_deg = {60, 90, 120};
  cv::imwrite((dir / "hand.png").string(), test::MakeDesignedHand(d).mask);
  const test::CliResult ok = test::RunCli("curve " + test::ShellQuote(dir / "hand.png") + " --crop");
  ASSERT_EQ(ok.code, 0) << ok.out;
  std::ifstream csv(dir / "hand.png.curve.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("bin,angle_deg", 0), 0u) << line;
  std::set<int> fingers;
  while (std::getline(csv, line)) fingers.insert(std::stoi(line.substr(line.rfind(',') + 1)));
  EXPECT_EQ(fingers, (std::set<int>{0, 1, 2, 3}));
  EXPECT_FALSE(cv::imread((dir / "hand.png.curve.png").string()).empty());
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(3, 1), cv::Size(1, 3)}) {
    const std::filesystem::path tiny = dir / ("tiny" + std::to_string(size.width) + "x" + std::to_string(size.height) + ".png");
    cv::imwrite(tiny.string(), cv::Mat(size, CV_8UC1, cv::Scalar(255)));
    const test::CliResult r = test::RunCli("curve " + test::ShellQuote(tiny) + " --crop");
    EXPECT_EQ(r.code, 1) << size << r.out;
    EXPECT_NE(r.out.find("no hand found"), std::string::npos) << size << r.out;
    EXPECT_EQ(r.out.find("OpenCV"), std::string::npos) << size << r.out;
  }
}

TEST(GestureCli, TrainEvalAndKfoldOnCrops) {
  test::TempDir dir("gesture_cli");
  WriteCropManifest(dir, false);
  const std::string manifest = test::ShellQuote(dir / "manifest.csv");
  const test::CliResult t = test::RunCli("--quiet train gestures --manifest " + manifest +
                                         " --classifier femd --input hand_crop --out " + test::ShellQuote(dir / "m.yml"));
  ASSERT_EQ(t.code, 0) << t.out;
  const test::CliResult e = test::RunCli("--quiet eval gestures --model " + test::ShellQuote(dir / "m.yml") +
                                         " --manifest " + manifest + " --input hand_crop --json --heatmap " +
                                         test::ShellQuote(dir / "heat.png"));
  ASSERT_EQ(e.code, 0) << e.out;
  for (const char* key : {"\"accuracy\"", "\"macro_f1\"", "\"labels\"", "\"confusion\"", "\"predictions\"", "\"s0\""}) {
    EXPECT_NE(e.out.find(key), std::string::npos) << key;
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "heat.png"));
  const test::CliResult k = test::RunCli("--quiet eval gestures --protocol kfold --folds 3 --classifier femd --manifest " +
                                         manifest + " --input hand_crop --heatmap " + test::ShellQuote(dir / "k.png"));
  ASSERT_EQ(k.code, 0) << k.out;
  EXPECT_NE(k.out.find("accuracy"), std::string::npos);
  EXPECT_NE(k.out.find("confusion"), std::string::npos);
}

}  // namespace
}  // namespace rgbdhand
