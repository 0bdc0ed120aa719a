// Run reports as JSON and self-contained HTML (see report.h).
#include "studio4d/pipeline/report.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "studio4d/core/file_io.h"
#include "studio4d/core/version.h"

using nlohmann::json;

namespace studio4d::pipeline {

namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

json OptionsJson(const RunOptions& o) {
  const FrameProcessorOptions& p = o.processor;
  return {{"capture", o.capture_dir.string()},
          {"calib", o.calib_path.string()},
          {"frames", o.frames},
          {"threads", o.threads},
          {"save_masks", o.save_masks},
          {"downscale", p.downscale},
          {"segment_method", segment::MethodName(p.segment.method)},
          {"voxel_m", p.hull.voxel_size},
          {"max_missing", p.hull.max_missing},
          {"min_views", p.hull.min_views},
          {"min_component", p.cleanup.min_component_area_fraction},
          {"smooth_iterations", p.cleanup.smooth_iterations},
          {"normal_rounds", p.cleanup.normal_rounds},
          {"decimate", p.cleanup.target_triangles},
          {"texture", TextureChoiceName(p.texture)},
          {"atlas_max_size", p.texturing.atlas_max_size},
          {"smoothness", p.texturing.smoothness},
          {"seam_leveling", p.texturing.seam_leveling},
          {"temporal_weight", p.texturing.temporal_weight},
          {"jpeg_quality", o.jpeg_quality}};
}

}  // namespace

std::string OutputOptionsText(const RunOptions& o) {
  json j = OptionsJson(o);
  for (const char* key : {"capture", "calib", "frames", "threads"}) j.erase(key);
  const FrameProcessorOptions& p = o.processor;
  const hull::HullOptions& h = p.hull;
  const texture::TextureOptions& t = p.texturing;
  if (h.bbox) {
    j["bbox"] = {h.bbox->min.x(), h.bbox->min.y(), h.bbox->min.z(),
                 h.bbox->max.x(), h.bbox->max.y(), h.bbox->max.z()};
  }
  j["hull"] = {h.auto_voxel_size, h.refine_steps,      h.block_size,
               h.top_cell_size,   h.min_edge_fraction, h.allow_blind_cameras,
               h.compute_normals};
  j["texturing"] = {static_cast<int>(t.selection),
                    t.depth_tolerance_m,
                    t.edge_margin_px,
                    t.min_cos,
                    t.photo_consistency,
                    t.outlier_distance,
                    t.padding,
                    t.visibility_max_width,
                    t.visibility_downscale};
  // Every segmentation setting: a mask depends on each of them.
  const segment::SegmentOptions& g = p.segment;
  const segment::SphericalOptions& sph = g.spherical;
  j["segment"] = {sph.rho_weight,
                  sph.rho_relative_to_background,
                  sph.theta_weight,
                  sph.phi_weight,
                  sph.dark_rho,
                  sph.k,
                  sph.min_noise_scale,
                  sph.max_background_median,
                  sph.photometric_compensation,
                  g.rgb.threshold,
                  g.rgb.noise_k,
                  g.mog2.var_threshold,
                  g.mog2.detect_shadows,
                  g.mog2.seed_passes,
                  static_cast<int>(g.chroma.key),
                  g.chroma.ratio,
                  g.chroma.min_level,
                  g.dark.threshold,
                  g.dark.min_auto,
                  g.dark.max_auto,
                  g.clean.open_radius,
                  g.clean.close_radius,
                  g.clean.min_blob_fraction,
                  g.clean.max_hole_fraction};
  j["board_height_m"] = o.board_height_m;
  return j.dump();
}

namespace {

json ReportJson(const core::Rig& rig, const RunOptions& options, const RunReport& report,
                const std::string& quality_json) {
  json frames = json::array();
  for (const RunFrame& f : report.frames) {
    frames.push_back({{"index", f.index},
                      {"ok", f.ok},
                      {"error", f.error},
                      {"empty", f.empty},
                      {"triangles", f.triangles},
                      {"vertices", f.vertices},
                      {"watertight", f.watertight},
                      {"bytes", f.bytes},
                      {"unseen_share", f.unseen_share},
                      {"charts", f.charts},
                      {"atlas", {f.atlas_width, f.atlas_height}},
                      {"ms",
                       {{"segment", f.times.segment_ms},
                        {"hull", f.times.hull_ms},
                        {"cleanup", f.times.cleanup_ms},
                        {"texture", f.times.texture_ms},
                        {"write", f.write_ms},
                        {"total", f.times.total_ms + f.write_ms}}},
                      {"warnings", f.warnings}});
  }
  json cameras = json::array();
  for (const core::Camera& c : rig.cameras) {
    cameras.push_back(
        {{"name", c.name}, {"rms_px", c.rms_px}, {"fx", c.fx()}, {"fy", c.fy()}});
  }
  json j = {{"software", fmt::format("studio4d {}", kVersion)},
            {"options", OptionsJson(options)},
            {"calibration",
             {{"source", report.calibration},
              {"rms_px", report.calibration_rms_px},
              {"seconds", report.calibrate_s},
              {"cameras", cameras}}},
            {"fingerprint",
             {{"take", report.fingerprint.take},
              {"calibration", report.fingerprint.calibration},
              {"setup", report.fingerprint.setup}}},
            {"frames_reused", report.frames_reused},
            {"calibration_reused", report.calibration_reused},
            {"frames_done", report.frames_done},
            {"frames_skipped", report.frames_skipped},
            {"frames_empty", report.frames_empty},
            {"warnings", report.warnings},
            {"threads", report.threads},
            {"seconds", report.seconds},
            {"setup_seconds", report.setup_seconds},
            {"frames_seconds", report.frames_seconds},
            {"frames", frames}};
  if (!quality_json.empty()) j["quality"] = json::parse(quality_json);
  return j;
}

// The rig seen from above: camera centres and viewing directions.
std::string RigSvg(const core::Rig& rig) {
  double extent = 0.5;
  for (const core::Camera& c : rig.cameras) {
    extent = std::max(extent, c.CentreInWorld().head<2>().cwiseAbs().maxCoeff());
  }
  extent *= 1.25;
  const double size = 360, scale = size / (2 * extent);
  auto X = [&](double x) { return size / 2 + x * scale; };
  auto Y = [&](double y) { return size / 2 - y * scale; };
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{0}' height='{0}' "
      "viewBox='0 0 {0} {0}'><rect width='{0}' height='{0}' fill='#f6f6f6'/>"
      "<circle cx='{1}' cy='{1}' r='3' fill='#999'/>",
      size, size / 2);
  for (const core::Camera& c : rig.cameras) {
    const Eigen::Vector3d centre = c.CentreInWorld();
    const Eigen::Vector3d axis =
        c.R.row(2).transpose();  // viewing direction in the world
    const double len = 0.35 * extent;
    svg += fmt::format(
        "<line x1='{:.1f}' y1='{:.1f}' x2='{:.1f}' y2='{:.1f}' stroke='#2a6' "
        "stroke-width='2'/>"
        "<circle cx='{:.1f}' cy='{:.1f}' r='4' fill='#264'/>"
        "<text x='{:.1f}' y='{:.1f}' font-size='11' font-family='sans-serif'>{}</text>",
        X(centre.x()), Y(centre.y()), X(centre.x() + len * axis.x()),
        Y(centre.y() + len * axis.y()), X(centre.x()), Y(centre.y()), X(centre.x()) + 6,
        Y(centre.y()) - 6, Escape(c.name));
  }
  return svg + "</svg>";
}

// Per-frame time per stage as stacked bars.
std::string TimingSvg(const RunReport& report) {
  const double width = 720, height = 220, left = 50, bottom = 20;
  double max_ms = 1;
  for (const RunFrame& f : report.frames)
    max_ms = std::max(max_ms, f.times.total_ms + f.write_ms);
  const size_t n = std::max<size_t>(report.frames.size(), 1);
  const double bar = (width - left) / n;
  std::string svg = fmt::format(
      "<svg xmlns='http://www.w3.org/2000/svg' width='{}' height='{}'>"
      "<text x='0' y='12' font-size='11' font-family='sans-serif'>{:.0f} ms</text>"
      "<text x='0' y='{}' font-size='11' font-family='sans-serif'>0</text>",
      width, height, max_ms, height - bottom);
  const char* colors[] = {"#4a8", "#48c", "#c84", "#a4c", "#888"};
  for (size_t i = 0; i < report.frames.size(); ++i) {
    const RunFrame& f = report.frames[i];
    const double parts[] = {f.times.segment_ms, f.times.hull_ms, f.times.cleanup_ms,
                            f.times.texture_ms, f.write_ms};
    double y = height - bottom;
    for (int k = 0; k < 5; ++k) {
      const double h = parts[k] / max_ms * (height - bottom - 16);
      y -= h;
      svg += fmt::format(
          "<rect x='{:.1f}' y='{:.1f}' width='{:.1f}' height='{:.1f}' fill='{}'/>",
          left + i * bar, y, std::max(bar - 1, 0.5), h, colors[k]);
    }
  }
  const char* names[] = {"segment", "hull", "cleanup", "texture", "write"};
  for (int k = 0; k < 5; ++k) {
    svg += fmt::format(
        "<rect x='{}' y='{}' width='10' height='10' fill='{}'/><text x='{}' y='{}' "
        "font-size='11' font-family='sans-serif'>{}</text>",
        left + 90 * k, height - 12, colors[k], left + 90 * k + 14, height - 3, names[k]);
  }
  return svg + "</svg>";
}

}  // namespace

std::string RunReportHtml(const core::Rig& rig, const RunOptions& options,
                          const RunReport& report, const std::string& quality_json) {
  std::string html =
      "<!doctype html><html><head><meta charset='utf-8'><title>studio4d run "
      "report</title>"
      // No favicon request: the page needs nothing beyond itself.
      "<link rel='icon' href='data:,'>"
      "<style>body{font-family:sans-serif;margin:2em;max-width:1000px}"
      "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 8px;"
      "text-align:right}th{background:#eee}pre{background:#f6f6f6;padding:8px}</style>"
      "</head><body><h1>studio4d run report</h1>";
  html += fmt::format(
      "<p>studio4d {}; capture <code>{}</code>; {} frames done, {} skipped, {} "
      "empty in {:.1f} s on {} threads.</p>",
      kVersion, Escape(options.capture_dir.string()), report.frames_done,
      report.frames_skipped, report.frames_empty, report.seconds, report.threads);
  html += "<pre>" + Escape(report.ToString()) + "</pre>";
  if (!quality_json.empty()) {
    html += "<h2>Quality against the ground truth</h2><pre>" +
            Escape(json::parse(quality_json).dump(2)) + "</pre>";
  }
  html += "<h2>Rig (from above)</h2>" + RigSvg(rig);
  html += "<h2>Calibration</h2><p>" + Escape(report.calibration) +
          "</p><table><tr><th>camera</th><th>size</th><th>fx</th><th>fy</th><th>k1</th>"
          "<th>RMS px</th></tr>";
  for (const core::Camera& c : rig.cameras) {
    html += fmt::format(
        "<tr><td>{}</td><td>{}x{}</td><td>{:.1f}</td><td>{:.1f}</td><td>{:.4f}</td>"
        "<td>{:.3f}</td></tr>",
        Escape(c.name), c.width, c.height, c.fx(), c.fy(), c.dist[0], c.rms_px);
  }
  html += "</table><h2>Time per frame and stage</h2>" + TimingSvg(report);
  html +=
      "<h2>Frames</h2><table><tr><th>frame</th><th>status</th><th>triangles</th>"
      "<th>watertight</th><th>unseen</th><th>charts</th><th>atlas</th><th>MB</th>"
      "<th>ms</th></tr>";
  for (const RunFrame& f : report.frames) {
    const std::string status = !f.ok ? "skipped: " + f.error : f.empty ? "empty" : "ok";
    html += fmt::format(
        "<tr><td>{}</td><td style='text-align:left'>{}</td><td>{}</td><td>{}</td>"
        "<td>{:.1f}%</td><td>{}</td><td>{}x{}</td><td>{:.2f}</td><td>{:.0f}</td></tr>",
        f.index, Escape(status), f.triangles, f.watertight ? "yes" : "no",
        100 * f.unseen_share, f.charts, f.atlas_width, f.atlas_height, f.bytes / 1e6,
        f.times.total_ms + f.write_ms);
  }
  html +=
      "</table><h2>Options</h2><pre>" + Escape(OptionsJson(options).dump(2)) + "</pre>";
  return html + "</body></html>\n";
}

void WriteRunReports(const Workspace& workspace, const core::Rig& rig,
                     const RunOptions& options, const RunReport& report,
                     const std::string& quality_json) {
  core::WriteFileAtomic(workspace.ReportJsonPath(),
                        ReportJson(rig, options, report, quality_json).dump(2) + "\n");
  core::WriteFileAtomic(workspace.ReportHtmlPath(),
                        RunReportHtml(rig, options, report, quality_json));
}

}  // namespace studio4d::pipeline
