// rgbdhand: the command-line tool. Parses the command line, dispatches to a subcommand and maps
// every failure to an exit code: 0 ok, 1 failure, 2 usage, 3 input/output, 4 a requested check failed.

#include <iostream>

#include <opencv2/core/utility.hpp>

#include "cli.h"
#include "rgbdhand/error.h"

int main(int argc, char** argv) {
  using namespace rgbdhand::cli;
  CLI::App app{
      "rgbdhand turns colour + depth (RGB-D) frames into hands: masks, contours, palm centres,\n"
      "fingertips, gestures and pointing rays in metric 3D.\n\n"
      "Exit codes: 0 ok, 1 failure, 2 usage error, 3 input/output error.\n"
      "Formats and examples: docs/formats.md. Each subcommand has its own --help.",
      "rgbdhand"};
  app.require_subcommand(1);
  app.fallthrough();
  app.set_version_flag("--version", std::string("rgbdhand ") + RGBDHAND_VERSION);
  GlobalOptions g;
  app.add_flag("-q,--quiet", g.quiet, "No progress bars or informational messages on stderr");

  AddInfoCommand(app, g);
  AddCloudCommand(app, g);
  AddFillHolesCommand(app, g);
  AddRegisterCommand(app, g);
  AddCalibrationCommand(app, g);
  AddViewCommand(app, g);
  AddSynthCommand(app, g);
  AddSkinCommands(app, g);
  AddSegmentCommands(app, g);
  AddGestureCommands(app, g);
  AddPointingCommands(app, g);
  AddRunCommands(app, g);  // run, eval tracking (issue 8)
  AddObjectCommands(app, g);  // train objects, eval objects (issue 9)
  AddReconstructCommand(app, g);  // reconstruct (issue 9)
  AddSkeletonCommands(app, g);  // eval skeleton (issue 11)

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "rgbdhand: " << e.what() << "\nRun with --help for usage.\n";
    return kExitUsage;
  } catch (const UsageError& e) {
    std::cerr << "rgbdhand: " << e.what() << "\n";
    return kExitUsage;
  } catch (const CheckFailed& e) {
    std::cerr << "rgbdhand: check failed: " << e.what() << "\n";
    return kExitCheckFailed;
  } catch (const rgbdhand::InvalidArgument& e) {
    std::cerr << "rgbdhand: invalid argument: " << e.what() << "\n";
    return kExitUsage;
  } catch (const rgbdhand::IoError& e) {
    std::cerr << "rgbdhand: " << e.what() << "\n";
    return kExitIo;
  } catch (const cv::Exception& e) {
    std::cerr << "rgbdhand: OpenCV error: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "rgbdhand: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitOk;
}
