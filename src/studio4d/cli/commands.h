// The subcommands of the `studio4d` binary. Each RunX(argc, argv) is a thin
// wrapper: it parses the options (CLI11) and calls the typed library function
// that the tests call directly. argv[0] is the subcommand name.
#pragma once

#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace studio4d::cli {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

// The table of subcommands, in the order `studio4d --help` lists them.
const std::vector<Command>& Commands();

// Parses argv into `app`; returns -1 to go on, or the exit code to return now
// (0 after --help, 2 after a usage error, which it prints on one line).
int ParseCommandLine(CLI::App& app, int argc, char** argv);

int RunImportCalib(int argc, char** argv);
int RunSynth(int argc, char** argv);
int RunDemo(int argc, char** argv);
int RunCalibrate(int argc, char** argv);
int RunReconstruct(int argc, char** argv);
int RunSegment(int argc, char** argv);
int RunTexture(int argc, char** argv);
int RunRun(int argc, char** argv);
int RunEval(int argc, char** argv);
int RunView(int argc, char** argv);
int RunLive(int argc, char** argv);
int RunRender(int argc, char** argv);
int RunCompose(int argc, char** argv);
int RunMakeCapture(int argc, char** argv);
int RunCameras(int argc, char** argv);
int RunRecord(int argc, char** argv);
int RunExtract(int argc, char** argv);
int RunLedSchedule(int argc, char** argv);

}  // namespace studio4d::cli
