// report.json and report.html of a run: per-stage timings, per-frame counts,
// the rig and the options. The HTML is one self-contained file (inline SVG,
// no scripts, no network) that any browser opens from disk.
#pragma once

#include <string>

#include "studio4d/core/rig.h"
#include "studio4d/pipeline/run.h"
#include "studio4d/pipeline/workspace.h"

namespace studio4d::pipeline {

// Writes workspace.ReportJsonPath() and ReportHtmlPath() atomically.
// `quality_json` (optional, a JSON object's text) adds the figures measured
// against ground truth.
void WriteRunReports(const Workspace& workspace, const core::Rig& rig,
                     const RunOptions& options, const RunReport& report,
                     const std::string& quality_json = "");

// The options that change a run's outputs, as text: what the setup
// fingerprint hashes (not the thread count, the frame range or the paths).
std::string OutputOptionsText(const RunOptions& options);

// The HTML page alone (tests look at it).
std::string RunReportHtml(const core::Rig& rig, const RunOptions& options,
                          const RunReport& report, const std::string& quality_json);

}  // namespace studio4d::pipeline
