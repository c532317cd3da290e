// handtrack: real-time markerless 3D hand tracking from a calibrated stereo camera.
#include <CLI/CLI.hpp>
#include <iostream>
#include <opencv2/core/utility.hpp>

#include "commands.hpp"
#include "handtrack/common/errors.hpp"
#ifdef HANDTRACK_HAVE_MPI
#include "handtrack/rating/mpi_rating.hpp"
#endif

namespace {

int run(int argc, char** argv) {
  CLI::App app{"handtrack: markerless 3D hand tracking from a calibrated stereo camera"};
  app.require_subcommand(1);
  handtrack::cli::addSynthCommand(app);
  handtrack::cli::addTrackCommand(app);
  handtrack::cli::addEvalCommand(app);
  handtrack::cli::addCalibrateCommand(app);
  handtrack::cli::addRecordCommand(app);
  handtrack::cli::addDemoCommand(app);
  handtrack::cli::addDevicesCommand(app);
  // OpenCV's own log lines would interleave with ours; errors reach the user as exceptions.
  cv::setBreakOnError(false);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const handtrack::Error& e) {
    std::cerr << "handtrack: error: " << e.what() << "\n";
    return 1;
  } catch (const cv::Exception& e) {
    std::cerr << "handtrack: error: " << e.err << " (in " << e.func << ")\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "handtrack: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
#ifdef HANDTRACK_HAVE_MPI
  // Under mpirun every rank runs this program with the same arguments (mpi_rating.hpp).
  handtrack::MpiEnvironment mpi(argc, argv);
  return mpi.finish(run(argc, argv));
#else
  return run(argc, argv);
#endif
}
