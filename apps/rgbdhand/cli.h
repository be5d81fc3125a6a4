#pragma once

// Shared pieces of the rgbdhand command-line tool: exit codes, global options, the subcommand
// registration functions (one per cmd_*.cpp file) and small helpers every subcommand uses.

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "rgbdhand/error.h"
#include "rgbdhand/recording.h"

namespace rgbdhand::cli {

enum ExitCode : int { kExitOk = 0, kExitFailure = 1, kExitUsage = 2, kExitIo = 3, kExitCheckFailed = 4 };

/// A run that completed but failed a check it was asked to make, e.g. run --max-memory-growth (exit 4).
class CheckFailed : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A command line that parsed but makes no sense (exit 2).
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct GlobalOptions {
  bool quiet = false;  ///< No progress bars, no informational messages on stderr.
};

/// Options every subcommand that reads a recording shares; AddInputOptions() registers them.
struct InputOptions {
  std::string input;            ///< Recording folder or depth image.
  std::string color;            ///< Colour image for a single-pair input.
  std::string calibration;      ///< Preset name or calibration file.
  double max_drift_ms = 20.0;   ///< Pairing tolerance.

  RecordingOptions ToRecordingOptions() const;
};

void AddInputOptions(CLI::App& cmd, InputOptions& in);
/// Opens the input described by `in`; errors are the reader's (IoError, InvalidArgument).
RecordingReader OpenInput(const InputOptions& in);

/// Writes a new recording (project format) at `out` from every frame of `reader` passed through
/// `transform`, with `calibration` as the new recording's calibration and ground truth carried
/// over. Shows progress; atomic (nothing appears at `out` unless every frame succeeded).
void TransformRecording(const RecordingReader& reader, const std::string& out, bool overwrite,
                        const RgbdCalibration& calibration,
                        const std::function<RgbdFrame(const RgbdFrame&)>& transform,
                        const std::string& label, const GlobalOptions& g);

/// True when `path` names a single image file (by extension) rather than a recording folder.
bool IsImagePath(const std::string& path);

/// Informational message on stderr unless --quiet.
void Note(const GlobalOptions& g, const std::string& message);
/// A k x k confusion matrix (rows = truth, columns = predicted, in `labels` order) as a PNG heat map:
/// row-normalised, white = 0, dark red = 1, counts written in. \throws IoError.
void WriteConfusionHeatMap(const std::string& path, const std::vector<std::string>& labels,
                           const std::vector<std::vector<int>>& confusion);

// One per subcommand file.
void AddInfoCommand(CLI::App& app, const GlobalOptions& g);
void AddCloudCommand(CLI::App& app, const GlobalOptions& g);
void AddFillHolesCommand(CLI::App& app, const GlobalOptions& g);
void AddRegisterCommand(CLI::App& app, const GlobalOptions& g);
void AddCalibrationCommand(CLI::App& app, const GlobalOptions& g);
void AddViewCommand(CLI::App& app, const GlobalOptions& g);
void AddSynthCommand(CLI::App& app, const GlobalOptions& g);  // synth (issue 3)
CLI::App* TrainCommand(CLI::App& app);  // the `train` parent (created on first use); children: skin, ...
CLI::App* EvalCommand(CLI::App& app);   // the `eval` parent (created on first use); children: skin, ...
void AddSkinCommands(CLI::App& app, const GlobalOptions& g);  // skin, train skin, eval skin (issue 4)
void AddSegmentCommands(CLI::App& app, const GlobalOptions& g);  // segment, eval segment (issue 5)
void AddGestureCommands(CLI::App& app, const GlobalOptions& g);  // curve, train/eval gestures (issue 6)
void AddPointingCommands(CLI::App& app, const GlobalOptions& g);  // eval pointing (issue 7)
void AddRunCommands(CLI::App& app, const GlobalOptions& g);  // run, eval tracking (issue 8)
void AddObjectCommands(CLI::App& app, const GlobalOptions& g);  // train/eval objects (issue 9)
void AddReconstructCommand(CLI::App& app, const GlobalOptions& g);  // reconstruct (issue 9)
void AddSkeletonCommands(CLI::App& app, const GlobalOptions& g);  // eval skeleton (issue 11)

}  // namespace rgbdhand::cli
