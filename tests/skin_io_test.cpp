// Skin models (training, save/load), manifests, the face sampler and the CLI end to end, all on
// small synthetic images the tests draw themselves.

#include <sys/wait.h>

#include <cstdio>
#include <fstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/skin_io.h"
#include "support/cli_runner.h"
#include "support/temp_dir.h"

namespace rgbdhand {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

// A skin-coloured ellipse (with noise) on a noisy blue/green background; the mask is the ellipse.
SkinTrainingImage MakeExample(int seed, cv::Size size = {64, 48}) {
  cv::RNG rng(uint64_t(seed) + 11);
  SkinTrainingImage ex;
  ex.bgr.create(size, CV_8UC3);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      ex.bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(uint8_t(rng.uniform(120, 250)), uint8_t(rng.uniform(60, 200)), uint8_t(rng.uniform(0, 60)));
    }
  }
  ex.mask = cv::Mat::zeros(size, CV_8UC1);
  const cv::Point centre(rng.uniform(20, size.width - 20), rng.uniform(16, size.height - 16));
  cv::ellipse(ex.mask, centre, cv::Size(14, 10), rng.uniform(0, 180), 0, 360, cv::Scalar(255), -1);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      if (ex.mask.at<uint8_t>(r, c)) {
        ex.bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(uint8_t(rng.uniform(90, 130)), uint8_t(rng.uniform(130, 170)), uint8_t(rng.uniform(190, 235)));
      }
    }
  }
  return ex;
}

std::vector<std::vector<SkinTrainingImage>> MakeSets() {
  std::vector<std::vector<SkinTrainingImage>> sets(2);
  for (int i = 0; i < 6; ++i) sets[i % 2].push_back(MakeExample(i));
  return sets;
}

SkinTrainParams SmallForest() {
  SkinTrainParams p;
  p.method = SkinMethod::kForest;
  p.bins = 16;
  p.samples_per_set = 1500;
  p.trees = 5;
  p.max_depth = 8;
  return p;
}

double F1Of(const SkinDetector& d, const SkinTrainingImage& ex) {
  return CompareSkinMasks(d.Detect(ex.bgr).mask, ex.mask).F1();
}

TEST(SkinModelTraining, HistogramLearnsSyntheticSkinAndThetaIsChosen) {
  SkinTrainParams tp;
  tp.method = SkinMethod::kHistogram;
  tp.bins = 16;
  int64_t last = 0;
  const SkinModel m = TrainSkinModel(MakeSets(), tp, [&last](int64_t done, int64_t total) {
    EXPECT_LE(done, total);
    last = done;
  });
  EXPECT_EQ(last, 6);
  EXPECT_EQ(m.method, SkinMethod::kHistogram);
  EXPECT_EQ(m.bins, 16);
  EXPECT_NEAR(cv::sum(m.skin_prob)[0], 1.0, 1e-4);
  EXPECT_NEAR(cv::sum(m.nonskin_prob)[0], 1.0, 1e-4);
  EXPECT_GT(m.theta, 0.0);
  SkinParams p;
  p.method = SkinMethod::kHistogram;
  const SkinDetector d(p, std::make_shared<const SkinModel>(m));
  EXPECT_GT(F1Of(d, MakeExample(100)), 0.95);
}

TEST(SkinModelTraining, RejectsMismatchedMaskAndEmptySets) {
  auto sets = MakeSets();
  sets[0][0].mask = cv::Mat::zeros(10, 10, CV_8UC1);
  SkinTrainParams tp;
  tp.method = SkinMethod::kHistogram;
  EXPECT_THROW(TrainSkinModel(sets, tp), InvalidArgument);
  EXPECT_THROW(TrainSkinModel({}, tp), InvalidArgument);
  EXPECT_THROW(TrainSkinModel({{}}, tp), InvalidArgument);
  tp.method = SkinMethod::kHsv;
  EXPECT_THROW(TrainSkinModel(MakeSets(), tp), InvalidArgument);
}

TEST(SkinModelIo, HistogramAndForestRoundTrip) {
  test::TempDir dir("rgbdhand-skin");
  const auto sets = MakeSets();
  SkinTrainParams hp;
  hp.method = SkinMethod::kHistogram;
  hp.bins = 16;
  for (const SkinTrainParams& tp : {hp, SmallForest()}) {
    const SkinModel m = TrainSkinModel(sets, tp);
    const fs::path path = dir / (ToString(tp.method) + ".yml");
    SaveSkinModel(path, m);
    const SkinModel back = LoadSkinModel(path);
    EXPECT_EQ(back.method, m.method);
    EXPECT_EQ(back.bins, m.bins);
    EXPECT_DOUBLE_EQ(back.theta, m.theta);
    EXPECT_EQ(cv::norm(back.skin_prob, m.skin_prob, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(back.nonskin_prob, m.nonskin_prob, cv::NORM_INF), 0.0);
    EXPECT_EQ(back.context.empty(), m.context.empty());
    EXPECT_EQ(m.context.empty(), tp.method == SkinMethod::kHistogram);
    SkinParams p;
    p.method = tp.method;
    const SkinDetector a(p, std::make_shared<const SkinModel>(m));
    const SkinDetector b(p, std::make_shared<const SkinModel>(back));
    const SkinTrainingImage test_image = MakeExample(200);
    const cv::Mat ma = a.Detect(test_image.bgr).mask, mb = b.Detect(test_image.bgr).mask;
    EXPECT_EQ(cv::countNonZero(ma != mb), 0) << ToString(tp.method);
    EXPECT_GT(CompareSkinMasks(ma, test_image.mask).F1(), 0.9) << ToString(tp.method);
  }
}

// A single-stage forest (--no-context, and every model file written before the context stage
// existed) saves without a context node and loads as one; a context node of the wrong width is a
// clear error, and so are absurd fold counts.
TEST(SkinModelIo, SingleStageForestAndBadContextStage) {
  test::TempDir dir("rgbdhand-skin");
  const auto sets = MakeSets();
  SkinTrainParams one = SmallForest();
  one.context = false;
  const SkinModel single = TrainSkinModel(sets, one);
  EXPECT_TRUE(single.context.empty());
  SaveSkinModel(dir / "single.yml", single);
  {
    std::ifstream in(dir / "single.yml");
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text.find("context"), std::string::npos);
  }
  const SkinModel back = LoadSkinModel(dir / "single.yml");
  EXPECT_TRUE(back.context.empty());
  SkinParams p;
  p.method = SkinMethod::kForest;
  const SkinTrainingImage test_image = MakeExample(201);
  EXPECT_GT(CompareSkinMasks(SkinDetector(p, std::make_shared<const SkinModel>(back)).Detect(test_image.bgr).mask,
                             test_image.mask)
                .F1(),
            0.9);
  // The first-stage forest stored as the context stage takes 22 features, not 36.
  SkinModel swapped = single;
  swapped.context = single.forest;
  SaveSkinModel(dir / "swapped.yml", swapped);
  try {
    LoadSkinModel(dir / "swapped.yml");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("inconsistent context"));
    EXPECT_THAT(e.what(), HasSubstr("features"));
  }
  for (int folds : {1, 11}) {
    SkinTrainParams bad = SmallForest();
    bad.context_folds = folds;
    EXPECT_THROW(TrainSkinModel(sets, bad), InvalidArgument) << folds;
    bad.context = false;
    EXPECT_TRUE(bad.Validate().empty()) << folds;  // the folds only matter for the context stage
  }
  // Fewer images than folds: the context stage cannot hold any out, and says so.
  try {
    TrainSkinModel({{MakeExample(1)}}, SmallForest());
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("at least 2 training images"));
    EXPECT_THAT(e.what(), HasSubstr("--no-context"));
  }
  EXPECT_FALSE(TrainSkinModel({{MakeExample(1)}}, one).forest.empty());
  // Two stages, trained twice with the same seed: the same votes.
  SkinParams gc_off = p;
  gc_off.forest.grabcut_iterations = 0;
  const SkinDetector a(gc_off, std::make_shared<const SkinModel>(TrainSkinModel(sets, SmallForest())));
  const SkinDetector b(gc_off, std::make_shared<const SkinModel>(TrainSkinModel(sets, SmallForest())));
  EXPECT_EQ(cv::countNonZero(a.Detect(test_image.bgr).mask != b.Detect(test_image.bgr).mask), 0);

  // GrabCut (on by default) seeds its k-means from the thread's cv::theRNG(): the detector starts it
  // from a fixed state, so the mask does not depend on what the thread drew before, and gives the
  // caller's state back untouched.
  const SkinDetector gc_on(p, std::make_shared<const SkinModel>(back));
  cv::theRNG() = cv::RNG(12345);
  const cv::Mat first = gc_on.Detect(test_image.bgr).mask;
  EXPECT_EQ(cv::theRNG().state, cv::RNG(12345).state);
  for (uint64_t state : {7ULL, 0xdeadbeefULL}) {
    cv::theRNG() = cv::RNG(state);
    EXPECT_EQ(cv::countNonZero(gc_on.Detect(test_image.bgr).mask != first), 0) << state;
  }
}

TEST(SkinModelIo, WrongKindMissingAndMismatchedMethod) {
  test::TempDir dir("rgbdhand-skin");
  {
    cv::FileStorage fs((dir / "other.yml").string(), cv::FileStorage::WRITE);
    fs << "kind" << "rgbdhand-calibration";
    fs << "fx" << 500.0;
  }
  try {
    LoadSkinModel(dir / "other.yml");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not an rgbdhand skin model"));
  }
  std::ofstream(dir / "garbage.yml") << "\x01\x02 this is not yaml: [";
  EXPECT_THROW(LoadSkinModel(dir / "garbage.yml"), IoError);
  EXPECT_THROW(LoadSkinModel(dir / "missing.yml"), IoError);
  SkinTrainParams hp;
  hp.method = SkinMethod::kHistogram;
  hp.bins = 8;
  SkinParams p;
  p.method = SkinMethod::kForest;
  try {
    SkinDetector d(p, std::make_shared<const SkinModel>(TrainSkinModel(MakeSets(), hp)));
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_THAT(e.what(), HasSubstr("needs a forest model"));
  }
}

void WriteSet(const fs::path& root, int n, int seed0, bool bad_mask = false) {
  fs::create_directories(root / "images");
  fs::create_directories(root / "masks");
  std::ofstream csv(root / "manifest.csv");
  csv << "id,image,mask\r\n";
  for (int i = 0; i < n; ++i) {
    SkinTrainingImage ex = MakeExample(seed0 + i);
    if (bad_mask && i == n - 1) ex.mask = cv::Mat::zeros(10, 12, CV_8UC1);
    const std::string id = "s" + std::to_string(i);
    cv::imwrite((root / "images" / (id + ".png")).string(), ex.bgr);
    cv::imwrite((root / "masks" / (id + ".png")).string(), ex.mask);
    csv << id << ",images/" << id << ".png,masks/" << id << ".png\r\n";
  }
}

TEST(SkinManifest, ReadsRowsAndReportsErrors) {
  test::TempDir dir("rgbdhand-skin");
  WriteSet(dir / "a", 3, 0);
  const auto entries = ReadSkinManifest(dir / "a" / "manifest.csv");
  ASSERT_EQ(entries.size(), 3u);
  EXPECT_EQ(entries[1].id, "s1");
  EXPECT_EQ(entries[1].image, dir / "a" / "images" / "s1.png");
  const SkinTrainingImage ex = ReadSkinExample(entries[0]);
  EXPECT_EQ(ex.bgr.type(), CV_8UC3);
  EXPECT_EQ(ex.mask.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(ex.mask != MakeExample(0).mask), 0);
  EXPECT_THROW(ReadSkinManifest(dir / "nope.csv"), IoError);
  std::ofstream(dir / "bad.csv") << "name,file\nx,y\n";
  EXPECT_THROW(ReadSkinManifest(dir / "bad.csv"), IoError);
  WriteSet(dir / "b", 2, 0, true);
  const auto bad = ReadSkinManifest(dir / "b" / "manifest.csv");
  try {
    ReadSkinExample(bad[1]);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is 12x10 but its image"));
  }
}

TEST(SkinFaceSampler, NoFaceInSyntheticImageGivesNoSample) {
  const FaceSampler faces;
  const SkinTrainingImage ex = MakeExample(3, {160, 120});
  EXPECT_FALSE(faces.DetectFace(ex.bgr).has_value());
  EXPECT_FALSE(faces.Sample(ex.bgr).region.has_value());
  EXPECT_THROW(FaceSampler(FaceSampleParams{.cascade = "/nonexistent/cascade.xml"}), IoError);
}

// ---- CLI end to end ---------------------------------------------------------------------------

using Result = test::CliResult;
using test::RunCli;
std::string Q(const fs::path& p) { return test::ShellQuote(p); }

TEST(SkinCli, TrainEvalAndDetectRoundTrip) {
  test::TempDir dir("rgbdhand-skin-cli");
  WriteSet(dir / "a", 3, 0);
  WriteSet(dir / "b", 3, 10);
  WriteSet(dir / "test", 3, 50);
  const fs::path model = dir / "hist.yml";
  Result r = RunCli("-q train skin --method histogram --bins 16 --manifest " + Q(dir / "a" / "manifest.csv") +
                    " --manifest " + Q(dir / "b" / "manifest.csv") + " --out " + Q(model));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_EQ(LoadSkinModel(model).method, SkinMethod::kHistogram);

  r = RunCli("-q eval skin --manifest " + Q(dir / "test" / "manifest.csv") + " --model " + Q(model) +
             " --method hsv,fix,histogram --json");
  ASSERT_EQ(r.code, 0) << r.out;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["rows"].size(), 3u);
  EXPECT_EQ(j["rows"][2]["method"], "histogram");
  EXPECT_GT(j["rows"][2]["f1"].get<double>(), 0.9);
  const int64_t pixels = 3 * 64 * 48;
  for (const auto& row : j["rows"]) {
    EXPECT_EQ(row["tp"].get<int64_t>() + row["fp"].get<int64_t>() + row["fn"].get<int64_t>() + row["tn"].get<int64_t>(), pixels);
    // Per image, in manifest order: the counts add up to the row's, the F1s average to its meanF1.
    ASSERT_EQ(row["per_image"].size(), 3u);
    int64_t tp = 0, fp = 0;
    double f1 = 0;
    for (const auto& im : row["per_image"]) {
      EXPECT_EQ(im["tp"].get<int64_t>() + im["fp"].get<int64_t>() + im["fn"].get<int64_t>() + im["tn"].get<int64_t>(), 64 * 48);
      tp += im["tp"].get<int64_t>();
      fp += im["fp"].get<int64_t>();
      f1 += im["f1"].get<double>();
      EXPECT_FALSE(im["sample"].get<bool>());  // no face in these images, no --sample
    }
    EXPECT_EQ(tp, row["tp"].get<int64_t>());
    EXPECT_EQ(fp, row["fp"].get<int64_t>());
    EXPECT_NEAR(f1 / 3, row["mean_image_f1"].get<double>(), 1e-12);
    EXPECT_EQ(row["per_image"][0]["id"], "s0");
  }

  r = RunCli("-q eval skin --manifest " + Q(dir / "test" / "manifest.csv") + " --method fix,maxmin --sweep --sample 0,0,5,5");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("meanF1"));
  EXPECT_THAT(r.out, HasSubstr("maxmin        0.1  0.1"));
  EXPECT_THAT(r.out, HasSubstr("maxmin        4.0  4.0"));

  // `skin IMAGE --model` alone selects the model's method.
  const fs::path mask = dir / "mask.png";
  r = RunCli("-q skin " + Q(dir / "test" / "images" / "s0.png") + " --model " + Q(model) + " --out " + Q(mask));
  ASSERT_EQ(r.code, 0) << r.out;
  const cv::Mat m = cv::imread(mask.string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_8UC1);
  EXPECT_EQ(m.size(), cv::Size(64, 48));
  EXPECT_GT(CompareSkinMasks(m, MakeExample(50).mask).F1(), 0.9);

  // Forests: two stages by default, one with --no-context; both detect.
  for (const bool context : {true, false}) {
    const fs::path forest = dir / (context ? "forest2.yml" : "forest1.yml");
    r = RunCli("-q train skin --no-face --samples-per-set 1000 --trees 4 --depth 8 --manifest " +
               Q(dir / "a" / "manifest.csv") + " --manifest " + Q(dir / "b" / "manifest.csv") + " --out " + Q(forest) +
               (context ? "" : " --no-context"));
    ASSERT_EQ(r.code, 0) << r.out;
    const SkinModel fm = LoadSkinModel(forest);
    EXPECT_EQ(fm.method, SkinMethod::kForest);
    EXPECT_EQ(fm.context.empty(), !context);
    r = RunCli("-q skin " + Q(dir / "test" / "images" / "s0.png") + " --model " + Q(forest) + " --no-face --out " + Q(mask));
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_GT(CompareSkinMasks(cv::imread(mask.string(), cv::IMREAD_UNCHANGED), MakeExample(50).mask).F1(), 0.8) << context;
  }
}

TEST(SkinCli, ClearErrors) {
  test::TempDir dir("rgbdhand-skin-cli");
  WriteSet(dir / "a", 2, 0);
  WriteSet(dir / "bad", 2, 0, true);
  const fs::path img = dir / "a" / "images" / "s0.png";
  Result r = RunCli("eval skin --manifest " + Q(dir / "missing.csv") + " --method hsv");
  EXPECT_EQ(r.code, 2) << r.out;
  r = RunCli("-q eval skin --manifest " + Q(dir / "bad" / "manifest.csv") + " --method hsv");
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_THAT(r.out, HasSubstr("but its image"));
  r = RunCli("skin " + Q(img) + " --method purple --out " + Q(dir / "m.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("unknown skin method 'purple'"));
  r = RunCli("skin " + Q(img) + " --method distnorm --out " + Q(dir / "m.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no frontal face"));
  EXPECT_FALSE(fs::exists(dir / "m.png"));
  r = RunCli("-q train skin --no-face --context-folds 1 --manifest " + Q(dir / "a" / "manifest.csv") + " --out " +
             Q(dir / "f.yml"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("context_folds must be in 2..10"));
  EXPECT_FALSE(fs::exists(dir / "f.yml"));
  r = RunCli("skin " + Q(img) + " --method histogram --out " + Q(dir / "m.png"));
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("needs a trained model"));
  std::ofstream(dir / "other.yml") << "%YAML:1.0\n---\nkind: \"something-else\"\n";
  r = RunCli("skin " + Q(img) + " --model " + Q(dir / "other.yml") + " --out " + Q(dir / "m.png"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_THAT(r.out, HasSubstr("not an rgbdhand skin model"));
  r = RunCli("train --help");
  EXPECT_EQ(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("skin"));
}

// Two colours that trade places: in "even" images P is skin and Q background, in "odd" ones the
// reverse, so no colour rule can work; the skin sample (a box inside the skin) tells them apart.
SkinTrainingImage MakeSwapped(int seed, bool odd) {
  cv::RNG rng(uint64_t(seed) + 7);
  const cv::Size size(64, 48);
  const cv::Vec3b p(110, 150, 210), q(80, 130, 170);
  SkinTrainingImage ex;
  ex.mask = cv::Mat::zeros(size, CV_8UC1);
  const cv::Rect skin(rng.uniform(4, 24), rng.uniform(4, 16), 36, 26);
  ex.mask(skin).setTo(255);
  ex.bgr.create(size, CV_8UC3);
  for (int r = 0; r < size.height; ++r) {
    for (int c = 0; c < size.width; ++c) {
      const bool in = ex.mask.at<uint8_t>(r, c) != 0;
      cv::Vec3b v = (in != odd) ? p : q;
      for (int k = 0; k < 3; ++k) v[k] = cv::saturate_cast<uint8_t>(v[k] + rng.uniform(-6, 7));
      ex.bgr.at<cv::Vec3b>(r, c) = v;
    }
  }
  ex.sample = cv::Rect(skin.x + 12, skin.y + 8, 12, 10);
  return ex;
}

TEST(SkinModelTraining, ForestAdaptsToTheImageThroughTheSkinSample) {
  std::vector<std::vector<SkinTrainingImage>> sets(2);
  for (int i = 0; i < 8; ++i) sets[i % 2].push_back(MakeSwapped(i, (i / 2) % 2 == 1));
  const SkinModel m = TrainSkinModel(sets, SmallForest());
  SkinParams p;
  p.method = SkinMethod::kForest;
  const SkinDetector d(p, std::make_shared<const SkinModel>(m));
  for (bool odd : {false, true}) {
    const SkinTrainingImage ex = MakeSwapped(100 + int(odd), odd);
    const cv::Mat mask = d.Detect(ex.bgr, SkinSample{.region = ex.sample}).mask;
    EXPECT_GT(CompareSkinMasks(mask, ex.mask).F1(), 0.9) << (odd ? "odd" : "even");
  }
}

}  // namespace
}  // namespace rgbdhand
