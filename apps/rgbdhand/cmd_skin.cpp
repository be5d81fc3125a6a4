// rgbdhand skin / train skin / eval skin: skin masks, trained skin models and their metrics.

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "progress.h"
#include "rgbdhand/image_io.h"
#include "rgbdhand/skin.h"
#include "rgbdhand/skin_io.h"

namespace rgbdhand::cli {
namespace {

const std::string kMethodList =
    "hsv, ycbcr, fix, distnorm, maxmin, fixhue, distnormhue, maxminhue (the last four need a face or --sample), "
    "histogram, forest (these two need --model)";

// Options that configure a detector, shared by `skin` and `eval skin`.
struct DetectorOptions {
  std::string model;
  std::string sample;  // x,y,w,h
  std::string cascade = kDefaultFaceCascade;
  double w1 = 1.0, w2 = 1.0;
  double theta = 0.0;
  double forest_threshold = 0.5;
  double forest_adaptive = 0;
  int grabcut = 3;
  double hue_min = 0.03, hue_max = 0.128;
  bool no_post = false;
  bool no_face = false;
};

void AddDetectorOptions(CLI::App& cmd, DetectorOptions& o) {
  cmd.add_option("--model", o.model,
                 "Model file from `rgbdhand train skin`; it carries its method (histogram or forest), so "
                 "--method may be left out")
      ->check(CLI::ExistingFile);
  cmd.add_option("--cascade", o.cascade, "Haar face cascade for the dynamic methods' skin sample")->capture_default_str();
  cmd.add_option("--w1", o.w1, "Lower weight of the dynamic ranges (distnorm: mu - w1 sigma; maxmin: w1 min e)")
      ->capture_default_str();
  cmd.add_option("--w2", o.w2, "Upper weight of the dynamic ranges (mu + w2 sigma; w2 max e)")->capture_default_str();
  cmd.add_option("--theta", o.theta,
                 "histogram: skin where P(c|skin)/P(c|non-skin) >= theta; 0 = the theta stored in the model")
      ->capture_default_str();
  cmd.add_option("--forest-threshold", o.forest_threshold, "forest: skin where the mean vote >= this, in (0, 1)")
      ->capture_default_str();
  cmd.add_option("--forest-adaptive", o.forest_adaptive,
                 "forest: per-image threshold by the adaptive rule (as ycbcr's) on the votes, from this value down to "
                 "--forest-threshold in steps of 0.05; 0 = off. Helps wide views with skin-coloured walls, costs "
                 "close-ups badly (docs/skin.md); try 0.9 for wide views of people")
      ->capture_default_str();
  cmd.add_option("--grabcut", o.grabcut, "forest: GrabCut refinement iterations per image; 0 = off")
      ->capture_default_str();
  cmd.add_option("--hue-min", o.hue_min, "hsv: lower hue bound, [0, 1]")->capture_default_str();
  cmd.add_option("--hue-max", o.hue_max, "hsv: upper hue bound, [0, 1]")->capture_default_str();
  cmd.add_flag("--no-post", o.no_post, "Skip the noise reduction (opening, closing, small-blob removal)");
  cmd.add_flag("--no-face", o.no_face,
               "forest: do not look for a face (its per-image cues then come from the histogram's confident pixels)");
}

SkinParams MakeParams(SkinMethod method, const DetectorOptions& o) {
  SkinParams p;
  p.method = method;
  p.grey.w1 = o.w1;
  p.grey.w2 = o.w2;
  p.histogram.theta = o.theta;
  p.forest.threshold = o.forest_threshold;
  p.forest.grabcut_iterations = o.grabcut;
  p.forest.adaptive_max = o.forest_adaptive;
  p.hsv.hue_min = o.hue_min;
  p.hsv.hue_max = o.hue_max;
  if (o.no_post) p.post = SkinPostParams{.open_px = 0, .close_px = 0, .min_blob_fraction = 0.0};
  return p;
}

std::optional<cv::Rect> ParseRegion(const std::string& text) {
  if (text.empty()) return std::nullopt;
  std::stringstream ss(text);
  int v[4];
  char comma;
  if (!(ss >> v[0] >> comma >> v[1] >> comma >> v[2] >> comma >> v[3]) || v[2] <= 0 || v[3] <= 0) {
    throw UsageError("--sample must be x,y,width,height with a positive width and height (got '" + text + "')");
  }
  return cv::Rect(v[0], v[1], v[2], v[3]);
}

std::shared_ptr<const SkinModel> LoadModelIfAny(const DetectorOptions& o) {
  if (o.model.empty()) return nullptr;
  return std::make_shared<const SkinModel>(LoadSkinModel(o.model));
}

// ---- rgbdhand skin IMAGE ---------------------------------------------------------------------------

struct SkinOptions {
  std::string image;
  std::string out;
  std::string method;
  DetectorOptions det;
};

void RunSkin(const SkinOptions& o, const GlobalOptions& g) {
  const std::shared_ptr<const SkinModel> model = LoadModelIfAny(o.det);
  SkinMethod method = SkinMethod::kHsv;
  if (!o.method.empty()) method = SkinMethodFromString(o.method);
  else if (model) method = model->method;
  const SkinDetector detector(MakeParams(method, o.det), model);
  const cv::Mat bgr = ReadColorImage(o.image);
  SkinSample sample;
  sample.region = ParseRegion(o.det.sample);
  if ((IsDynamic(method) || (method == SkinMethod::kForest && !o.det.no_face)) && !sample.region) {
    const FaceSampler faces(FaceSampleParams{.cascade = o.det.cascade});
    sample = faces.Sample(bgr);
    if (!sample.region && IsDynamic(method)) {
      throw InvalidArgument("method " + ToString(method) + " needs a skin sample, but no frontal face was found in " +
                            o.image + "; give one with --sample x,y,width,height");
    }
  }
  if (sample.region) {
    Note(g, "skin sample: " + std::to_string(sample.region->x) + "," + std::to_string(sample.region->y) + " " +
                std::to_string(sample.region->width) + "x" + std::to_string(sample.region->height));
  }
  const SkinResult r = detector.Detect(bgr, sample);
  WriteImage(o.out, r.mask);
  const double fraction = double(cv::countNonZero(r.mask)) / double(r.mask.total());
  Note(g, "skin (" + ToString(method) + "): " + std::to_string(int(std::lround(100 * fraction))) + " % of the image -> " + o.out);
}

// ---- rgbdhand train skin ---------------------------------------------------------------------------

struct TrainOptions {
  std::vector<std::string> manifests;
  std::string out;
  std::string method = "forest";
  SkinTrainParams params;
  int limit = 0;
  bool no_face = false;
  bool no_context = false;
  std::string cascade = kDefaultFaceCascade;
};

std::vector<SkinTrainingImage> LoadSet(const std::string& manifest, int limit, const GlobalOptions& g) {
  std::vector<SkinManifestEntry> entries = ReadSkinManifest(manifest);
  if (limit > 0 && int(entries.size()) > limit) entries.resize(limit);
  std::vector<SkinTrainingImage> set;
  Progress p("reading " + manifest, int64_t(entries.size()), !g.quiet);
  for (size_t i = 0; i < entries.size(); ++i) {
    set.push_back(ReadSkinExample(entries[i]));
    p.Update(int64_t(i + 1));
  }
  p.Finish();
  return set;
}

void RunTrain(TrainOptions o, const GlobalOptions& g) {
  o.params.method = SkinMethodFromString(o.method);
  o.params.context = !o.no_context;
  ThrowIfInvalid(o.params.Validate(), "train skin");
  std::vector<std::vector<SkinTrainingImage>> sets;
  for (const std::string& m : o.manifests) sets.push_back(LoadSet(m, o.limit, g));
  if (o.params.method == SkinMethod::kForest && !o.no_face) {
    const FaceSampler faces(FaceSampleParams{.cascade = o.cascade});
    int64_t total = 0, done = 0, found = 0;
    for (const auto& set : sets) total += int64_t(set.size());
    Progress p("finding faces", total, !g.quiet);
    for (auto& set : sets) {
      for (SkinTrainingImage& im : set) {
        im.sample = faces.Sample(im.bgr).region;
        found += im.sample.has_value();
        p.Update(++done);
      }
    }
    p.Finish();
    Note(g, "face samples found in " + std::to_string(found) + " of " + std::to_string(total) + " training images");
  }
  int64_t images = 0;
  for (const auto& set : sets) images += int64_t(set.size());
  // TrainSkinModel reports one step per image and pass (the forest makes two passes).
  Progress p("training " + o.method, images * (o.params.method == SkinMethod::kForest ? 2 : 1), !g.quiet);
  const SkinModel model = TrainSkinModel(sets, o.params, [&p](int64_t done, int64_t) { p.Update(done); });
  p.Finish();
  SaveSkinModel(o.out, model);
  Note(g, "wrote " + ToString(model.method) + " skin model to " + o.out + " (" + std::to_string(model.bins) +
              " bins, theta " + std::to_string(model.theta) + ")");
}

// ---- rgbdhand eval skin ----------------------------------------------------------------------------

struct EvalOptions {
  std::string manifest;
  std::string methods = "all";
  DetectorOptions det;
  bool sweep = false;
  bool json = false;
  int limit = 0;
};

struct Row {
  std::string method;
  double w1 = NAN, w2 = NAN;
  SkinConfusion total;
  double mean_f1 = 0;
  int images = 0;
  int no_sample = 0;
  std::vector<SkinConfusion> per_image;  ///< In manifest order.
};

void PrintTable(const std::vector<Row>& rows, const std::string& manifest) {
  std::printf("skin evaluation on %s (%d images; pixels counted over the whole set)\n", manifest.c_str(),
              rows.empty() ? 0 : rows[0].images);
  std::printf("%-12s %4s %4s %10s %10s %10s %10s %6s %6s %6s %6s %6s %6s %7s %6s\n", "method", "w1", "w2", "TP", "FP",
              "FN", "TN", "PPV", "TPR", "SPC", "NPV", "ACC", "F1", "meanF1", "noface");
  for (const Row& r : rows) {
    char w1[16] = "-", w2[16] = "-";
    if (!std::isnan(r.w1)) std::snprintf(w1, sizeof w1, "%.1f", r.w1);
    if (!std::isnan(r.w2)) std::snprintf(w2, sizeof w2, "%.1f", r.w2);
    const SkinConfusion& m = r.total;
    std::printf("%-12s %4s %4s %10lld %10lld %10lld %10lld %6.3f %6.3f %6.3f %6.3f %6.3f %6.3f %7.3f %6d\n",
                r.method.c_str(), w1, w2, (long long)m.tp, (long long)m.fp, (long long)m.fn, (long long)m.tn, m.Precision(),
                m.Recall(), m.Specificity(), m.Npv(), m.Accuracy(), m.F1(), r.mean_f1, r.no_sample);
  }
}

std::vector<SkinMethod> ParseMethods(const std::string& text, bool have_model, SkinMethod model_method) {
  std::vector<SkinMethod> out;
  if (text == "all") {
    for (SkinMethod m : AllSkinMethods()) {
      if (!NeedsModel(m) || (have_model && (m == SkinMethod::kHistogram || model_method == SkinMethod::kForest))) {
        out.push_back(m);
      }
    }
    return out;
  }
  std::stringstream ss(text);
  std::string name;
  while (std::getline(ss, name, ',')) {
    if (!name.empty()) out.push_back(SkinMethodFromString(name));
  }
  if (out.empty()) throw UsageError("--method names no method");
  return out;
}

void RunEval(const EvalOptions& o, const GlobalOptions& g) {
  const std::shared_ptr<const SkinModel> model = LoadModelIfAny(o.det);
  const std::vector<SkinMethod> methods =
      ParseMethods(o.methods, model != nullptr, model ? model->method : SkinMethod::kHistogram);
  // Build every detector first, so a bad method/model combination fails before any work.
  std::vector<SkinDetector> detectors;
  for (SkinMethod m : methods) detectors.emplace_back(MakeParams(m, o.det), NeedsModel(m) ? model : nullptr);

  std::vector<SkinManifestEntry> entries = ReadSkinManifest(o.manifest);
  if (o.limit > 0 && int(entries.size()) > o.limit) entries.resize(o.limit);
  std::vector<SkinTrainingImage> images;
  {
    Progress p("reading images", int64_t(entries.size()), !g.quiet);
    for (size_t i = 0; i < entries.size(); ++i) {
      images.push_back(ReadSkinExample(entries[i]));
      p.Update(int64_t(i + 1));
    }
    p.Finish();
  }
  bool any_dynamic = false;
  for (SkinMethod m : methods) any_dynamic = any_dynamic || IsDynamic(m) || (m == SkinMethod::kForest && !o.det.no_face);
  std::vector<SkinSample> samples(images.size());
  if (any_dynamic) {
    const std::optional<cv::Rect> region = ParseRegion(o.det.sample);
    if (region) {
      for (SkinSample& s : samples) s.region = region;
    } else {
      const FaceSampler faces(FaceSampleParams{.cascade = o.det.cascade});
      Progress p("finding faces", int64_t(images.size()), !g.quiet);
      for (size_t i = 0; i < images.size(); ++i) {
        samples[i] = faces.Sample(images[i].bgr);
        p.Update(int64_t(i + 1));
      }
      p.Finish();
    }
  }
  const std::vector<double> grid = {0.1, 1, 1.5, 2, 3, 4};
  std::vector<Row> rows;
  for (size_t k = 0; k < methods.size(); ++k) {
    const SkinMethod m = methods[k];
    std::vector<std::pair<double, double>> weights;
    if (IsDynamic(m) && o.sweep) {
      for (double a : grid)
        for (double b : grid) weights.emplace_back(a, b);
    } else if (IsDynamic(m)) {
      weights.emplace_back(o.det.w1, o.det.w2);
    } else {
      weights.emplace_back(NAN, NAN);
    }
    Progress p("eval " + ToString(m), int64_t(weights.size() * images.size()), !g.quiet);
    int64_t done = 0;
    for (const auto& [w1, w2] : weights) {
      const SkinDetector det = std::isnan(w1) ? detectors[k] : detectors[k].WithWeights(w1, w2);
      Row row;
      row.method = ToString(m);
      row.w1 = w1;
      row.w2 = w2;
      double f1_sum = 0;
      for (size_t i = 0; i < images.size(); ++i) {
        cv::Mat predicted;
        if (IsDynamic(m) && !samples[i].region) {
          predicted = cv::Mat::zeros(images[i].bgr.size(), CV_8UC1);  // no face: nothing detected
          ++row.no_sample;
        } else {
          const bool use_sample = !(m == SkinMethod::kForest && o.det.no_face);
          predicted = det.Detect(images[i].bgr, use_sample ? samples[i] : SkinSample{}).mask;
        }
        const SkinConfusion c = CompareSkinMasks(predicted, images[i].mask);
        row.per_image.push_back(c);
        row.total += c;
        f1_sum += c.F1();
        p.Update(++done);
      }
      row.images = int(images.size());
      row.mean_f1 = images.empty() ? 0 : f1_sum / double(images.size());
      rows.push_back(row);
    }
    p.Finish();
  }
  if (o.json) {
    nlohmann::ordered_json j;
    j["manifest"] = o.manifest;
    j["images"] = images.size();
    j["model"] = o.det.model;
    j["rows"] = nlohmann::json::array();
    for (const Row& r : rows) {
      const SkinConfusion& m = r.total;
      nlohmann::ordered_json x;
      x["method"] = r.method;
      x["w1"] = std::isnan(r.w1) ? nlohmann::json(nullptr) : nlohmann::json(r.w1);
      x["w2"] = std::isnan(r.w2) ? nlohmann::json(nullptr) : nlohmann::json(r.w2);
      x["tp"] = m.tp;
      x["fp"] = m.fp;
      x["fn"] = m.fn;
      x["tn"] = m.tn;
      x["precision"] = m.Precision();
      x["recall"] = m.Recall();
      x["specificity"] = m.Specificity();
      x["npv"] = m.Npv();
      x["accuracy"] = m.Accuracy();
      x["f1"] = m.F1();
      x["mean_image_f1"] = r.mean_f1;
      x["images_without_sample"] = r.no_sample;
      x["per_image"] = nlohmann::json::array();
      for (size_t i = 0; i < r.per_image.size(); ++i) {
        const SkinConfusion& c = r.per_image[i];
        x["per_image"].push_back({{"id", entries[i].id}, {"tp", c.tp}, {"fp", c.fp}, {"fn", c.fn}, {"tn", c.tn},
                                  {"f1", c.F1()}, {"sample", samples[i].region.has_value()}});
      }
      j["rows"].push_back(x);
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  PrintTable(rows, o.manifest);
  for (const Row& r : rows) {
    if (r.no_sample > 0) {
      Note(g, "note: noface = images where no frontal face was found; a dynamic method detects nothing there");
      break;
    }
  }
}

}  // namespace

void AddSkinCommands(CLI::App& app, const GlobalOptions& g) {
  {
    auto o = std::make_shared<SkinOptions>();
    CLI::App* cmd = app.add_subcommand(
        "skin",
        "Write the skin mask of one colour image (8-bit PNG, 255 = skin, the image's size). Methods: " + kMethodList +
            ". The dynamic methods take their skin sample from the nose patch of the largest frontal face "
            "(Haar cascade) or from --sample. Formulas and defaults: docs/skin.md.");
    cmd->add_option("image", o->image, "Colour image (any format OpenCV reads)")->required()->check(CLI::ExistingFile);
    cmd->add_option("--out", o->out, "Output mask (.png)")->required();
    cmd->add_option("--method", o->method, "Method name (default: the model's method with --model, else hsv)");
    cmd->add_option("--sample", o->det.sample, "Skin sample region x,y,width,height for the dynamic methods");
    AddDetectorOptions(*cmd, o->det);
    cmd->callback([o, &g] { RunSkin(*o, g); });
  }
  {
    auto o = std::make_shared<TrainOptions>();
    CLI::App* cmd = TrainCommand(app)->add_subcommand(
        "skin",
        "Train a skin model from image + mask manifests (id,image,mask; skin where mask > 127) and write it "
        "as YAML. histogram = Bayesian RGB histogram (Jones and Rehg) with the F1-best ratio threshold; "
        "forest = a random forest over colour, neighbourhood and per-image adapted cues (it includes the "
        "histogram). Every manifest weighs the same.");
    cmd->add_option("--manifest", o->manifests, "Training manifest; repeat for several data sets")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--out", o->out, "Model file to write (.yml)")->required();
    cmd->add_option("--method", o->method, "histogram or forest")->capture_default_str();
    cmd->add_option("--bins", o->params.bins, "Histogram bins per channel, 2..256")->capture_default_str();
    cmd->add_option("--samples-per-set", o->params.samples_per_set, "forest: training pixels drawn from each manifest")
        ->capture_default_str();
    cmd->add_option("--trees", o->params.trees, "forest: number of trees")->capture_default_str();
    cmd->add_option("--depth", o->params.max_depth, "forest: maximum tree depth")->capture_default_str();
    cmd->add_option("--seed", o->params.seed, "Pixel sampling seed")->capture_default_str();
    cmd->add_option("--limit", o->limit, "Use at most this many images of each manifest; 0 = all")->capture_default_str();
    cmd->add_flag("--no-face", o->no_face, "forest: do not look for faces (no face-sample cues)");
    cmd->add_flag("--no-context", o->no_context,
                  "forest: train a single stage (no auto-context forest over the first stage's probabilities)");
    cmd->add_option("--context-folds", o->params.context_folds,
                    "forest: folds whose held-out first-stage probabilities train the context stage, 2..10")
        ->capture_default_str();
    cmd->add_option("--cascade", o->cascade, "Haar face cascade for the face-sample cues")->capture_default_str();
    cmd->callback([o, &g] { RunTrain(*o, g); });
  }
  {
    auto o = std::make_shared<EvalOptions>();
    CLI::App* cmd = EvalCommand(app)->add_subcommand(
        "skin",
        "Run skin methods on every image of a manifest and print TP, FP, FN, TN, precision (PPV), recall "
        "(TPR), specificity (SPC), NPV, accuracy and F1 over all pixels of the set, plus the mean per-image "
        "F1. Dynamic methods find a face per image; where none is found they detect nothing (column noface).");
    cmd->add_option("--manifest", o->manifest, "Evaluation manifest (id,image,mask)")->required()->check(CLI::ExistingFile);
    cmd->add_option("--method", o->methods,
                    "Comma-separated methods, or 'all' (every method the given model allows). Methods: " + kMethodList)
        ->capture_default_str();
    cmd->add_option("--sample", o->det.sample, "Use this region x,y,width,height as every image's skin sample");
    AddDetectorOptions(*cmd, o->det);
    cmd->add_flag("--sweep", o->sweep, "Dynamic methods: one row per (w1, w2) in {0.1, 1, 1.5, 2, 3, 4}^2");
    cmd->add_flag("--json", o->json,
                  "Print JSON instead of the table: per method the totals, and per_image: one "
                  "{id, tp, fp, fn, tn, f1, sample} per manifest row");
    cmd->add_option("--limit", o->limit, "Use at most this many images; 0 = all")->capture_default_str();
    cmd->callback([o, &g] { RunEval(*o, g); });
  }
}

}  // namespace rgbdhand::cli
