// Our half of the peers-side-by-side bench (bench/peers.sh): one program with
// two steps around the peers' Python scripts (bench/peers/*.py).
//
//   peers_bench inputs DIR   renders the synthetic studio's studio preset,
//                            writes the peers' inputs (masks, cameras, scalar
//                            volumes) and times our stages on them;
//   peers_bench report DIR   reads what the peers wrote, scores both sides
//                            against the truth and prints the table.
//
// Our timings are taken on one core (the thread pinned to CPU 0, TBB and
// OpenCV limited to one thread), as peers.sh runs the peers under
// `taskset -c 0`. Rendering and scoring use all cores; they are not timed.
//
// The peers compared (docs/BENCHMARKS.md, "Peers side by side"):
//  - segmentation: OpenCV's BackgroundSubtractorMOG2, called here directly;
//  - visual hull: Open3D's VoxelGrid.carve_silhouette. Open3D's cameras are
//    pinholes, so both sides get a distortion-free copy of the studio rig
//    and masks rendered through it from the truth mesh (no resampling);
//  - marching cubes: VTK's vtkFlyingEdges3D and vtkMarchingCubes on the
//    actor's signed distance sampled on the hull's lattice.
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/video/background_segm.hpp>

#include "studio4d/eval/mesh_distance.h"
#include "studio4d/hull/visual_hull.h"
#include "studio4d/mesh/marching_cubes.h"
#include "studio4d/mesh/mesh_io.h"
#include "studio4d/mesh/topology.h"
#include "studio4d/render/rasterizer.h"
#include "studio4d/segment/mask_metrics.h"
#include "studio4d/segment/segmenter.h"
#include "studio4d/synth/studio.h"

namespace studio4d {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int kFrame = 0;        // the take's frame every stage works on
constexpr int kSegmentRuns = 5;  // timed runs per camera image
constexpr int kHullRuns = 5;
constexpr int kMcRuns = 7;
// Voxel sizes in millimetres; the box is a whole number of centimetres so
// both lattices cover the same volume.
constexpr int kVoxelsMm[] = {10, 5};
// Space between the actor and the box (m): the hull is wider than the actor.
constexpr double kBoxPad = 0.08;

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// One core for the timed parts, as the peers get under taskset -c 0.
void PinToCpu0() {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(0, &set);
  if (sched_setaffinity(0, sizeof(set), &set) != 0) {
    fmt::print(stderr, "peers_bench: could not pin to CPU 0; timings are not one-core\n");
  }
}

void UnpinCpu() {
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c = 0; c < CPU_SETSIZE; ++c) CPU_SET(c, &set);
  sched_setaffinity(0, sizeof(set), &set);
}

template <typename T>
void WriteRaw(const fs::path& path, const std::vector<T>& data) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(data.data()),
              static_cast<std::streamsize>(data.size() * sizeof(T)));
    if (!out) throw std::runtime_error("cannot write " + tmp.string());
  }
  fs::rename(tmp, path);
}

template <typename T>
std::vector<T> ReadRaw(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  const auto bytes = fs::file_size(path);
  std::vector<T> data(bytes / sizeof(T));
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(bytes));
  return data;
}

void WriteJson(const fs::path& path, const Json& json) {
  const fs::path tmp = path.string() + ".tmp";
  std::ofstream(tmp) << json.dump(1) << "\n";
  fs::rename(tmp, path);
}

Json ReadJson(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot read " + path.string());
  return Json::parse(in);
}

// The lattice of one voxel size: Open3D's voxel centres, which are also the
// corners of our hull's grid and the samples of the marching-cubes volume.
struct Lattice {
  int voxel_mm = 0;
  double voxel = 0;
  Eigen::Vector3d origin;  // lower corner of Open3D's first voxel
  Eigen::Vector3i dims;    // voxels (= lattice points) per axis
  Eigen::Vector3d Point(int i, int j, int k) const {
    return origin + voxel * (Eigen::Vector3d(i, j, k).array() + 0.5).matrix();
  }
  size_t size() const { return static_cast<size_t>(dims.prod()); }
  std::string Tag() const { return fmt::format("{}mm", voxel_mm); }
};

Lattice MakeLattice(const Eigen::AlignedBox3d& bounds, int voxel_mm) {
  Lattice l;
  l.voxel_mm = voxel_mm;
  l.voxel = voxel_mm / 1000.0;
  const Eigen::Vector3d lo = ((bounds.min().array() - kBoxPad) * 100).floor() / 100;
  const Eigen::Vector3d hi = ((bounds.max().array() + kBoxPad) * 100).ceil() / 100;
  l.origin = lo;
  const Eigen::Vector3d cm = ((hi - lo) * 100).array().round();
  l.dims = (cm * (10.0 / voxel_mm)).cast<int>();
  return l;
}

Json MatJson(const Eigen::Matrix3d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

// ---------------------------------------------------------------------------
// Segmentation: ours (spherical) against OpenCV's MOG2, on the studio's images.

Json SegmentationSide(const synth::SyntheticStudio& studio,
                      const synth::FrameImages& frame) {
  const int cameras = studio.num_cameras();
  const int backgrounds = studio.options().background_frames;
  std::vector<std::vector<cv::Mat>> background(cameras);
  tbb::parallel_for(0, cameras, [&](int c) {
    for (int b = 0; b < backgrounds; ++b) {
      background[c].push_back(studio.RenderBackground(c, b));
    }
  });

  PinToCpu0();
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  Json rows = Json::array();
  // A method times as make(camera) -> its per-camera state (built outside
  // the timed region) and run(state, image) -> the mask.
  struct Side {
    std::string name;
    std::vector<double> ms;  // per camera, median of the runs
    std::vector<double> f1;
  };
  auto time_masks = [&](Side* side, auto&& make, auto&& run) {
    for (int c = 0; c < cameras; ++c) {
      auto state = make(c);
      std::vector<double> runs;
      cv::Mat mask = run(state, frame.images[c]);  // warm-up, untimed
      for (int r = 0; r < kSegmentRuns; ++r) {
        const auto start = Clock::now();
        mask = run(state, frame.images[c]);
        runs.push_back(MsSince(start));
      }
      side->ms.push_back(Median(runs));
      side->f1.push_back(segment::CompareMasks(mask, frame.masks[c]).f1);
    }
  };
  auto segmenter_side = [&](const std::string& name, segment::Method method) {
    Side side{name, {}, {}};
    segment::SegmentOptions options;
    options.method = method;
    time_masks(
        &side, [&](int c) { return segment::MakeSegmenter(background[c], options); },
        [](auto& segmenter, const cv::Mat& image) { return segmenter->Segment(image); });
    return side;
  };
  std::vector<Side> sides;
  sides.push_back(segmenter_side("ours: spherical (Segmenter, with cleaning)",
                                 segment::Method::kSpherical));
  // The peer as OpenCV ships it: its defaults (history 500, var_threshold 16,
  // shadows marked), trained on the empty studio, then frozen (learning rate
  // 0) for the take so that repeated runs see one model. Shadows (127) count
  // as background. No cleaning: the raw output.
  {
    Side side{"peer: OpenCV MOG2 apply (defaults, raw)", {}, {}};
    time_masks(
        &side,
        [&](int c) {
          cv::Ptr<cv::BackgroundSubtractorMOG2> mog2 =
              cv::createBackgroundSubtractorMOG2();
          cv::Mat ignored;
          for (const cv::Mat& b : background[c]) mog2->apply(b, ignored, -1);
          return mog2;
        },
        [](auto& mog2, const cv::Mat& image) {
          cv::Mat raw, mask;
          mog2->apply(image, raw, 0);
          cv::compare(raw, 127, mask, cv::CMP_GT);
          return mask;
        });
    sides.push_back(side);
  }
  // The same peer through our interface: MOG2 seeded as segmenter.h does it,
  // then our mask cleaning, so only the classifier differs from ours.
  sides.push_back(segmenter_side("peer: OpenCV MOG2 in our Segmenter (with cleaning)",
                                 segment::Method::kMog2));
  UnpinCpu();

  for (const Side& s : sides) {
    double total = 0, f1_sum = 0, f1_min = 1;
    for (int c = 0; c < cameras; ++c) {
      total += s.ms[c];
      f1_sum += s.f1[c];
      f1_min = std::min(f1_min, s.f1[c]);
    }
    rows.push_back({{"name", s.name},
                    {"ms_per_image", total / cameras},
                    {"f1_mean", f1_sum / cameras},
                    {"f1_min", f1_min}});
  }
  return rows;
}

// ---------------------------------------------------------------------------
// Visual hull and marching cubes: ours, and the peers' inputs.

int Inputs(const fs::path& dir) {
  fs::create_directories(dir);
  synth::SynthOptions options;
  options.preset = synth::Preset::kStudio;
  options.frames = kFrame + 1;
  options.calibration_frames = 1;  // the board is never rendered here
  const auto render_start = Clock::now();
  const synth::SyntheticStudio studio(options);
  const synth::FrameImages frame = studio.RenderFrame(kFrame);
  Json meta;
  meta["preset"] = synth::PresetName(options.preset);
  meta["seed"] = options.seed;
  meta["frame"] = kFrame;
  meta["background_frames"] = options.background_frames;

  Json segmentation = SegmentationSide(studio, frame);

  // A distortion-free copy of the rig (Open3D's pinhole model) and the truth
  // mesh's silhouettes through it: exact masks, no undistortion remap.
  core::Rig pinhole = studio.rig();
  for (core::Camera& c : pinhole.cameras) c.dist = {0, 0, 0, 0, 0};
  std::vector<cv::Mat> masks(pinhole.size());
  tbb::parallel_for(0, pinhole.size(), [&](int c) {
    render::RenderOptions ro;
    ro.shade = false;
    masks[c] = render::Rasterizer(pinhole.cameras[c]).Render(frame.mesh, ro).Mask();
  });
  fs::create_directories(dir / "masks");
  Json cameras = Json::array();
  for (int c = 0; c < pinhole.size(); ++c) {
    const core::Camera& cam = pinhole.cameras[c];
    const std::string file = fmt::format("masks/{}.u8", cam.name);
    WriteRaw(dir / file, std::vector<uint8_t>(masks[c].datastart, masks[c].dataend));
    cameras.push_back({{"name", cam.name},
                       {"width", cam.width},
                       {"height", cam.height},
                       {"K", MatJson(cam.K)},
                       {"R", MatJson(cam.R)},
                       {"t", {cam.t.x(), cam.t.y(), cam.t.z()}},
                       {"mask", file}});
  }
  meta["cameras"] = cameras;
  mesh::WriteMeshFile(dir / "truth.ply", frame.mesh);
  const synth::Actor actor = studio.ActorAt(kFrame);
  meta["render_s"] = MsSince(render_start) / 1000;

  Json hulls = Json::array(), volumes = Json::array();
  for (int voxel_mm : kVoxelsMm) {
    const Lattice lat = MakeLattice(actor.Bounds(), voxel_mm);
    // The actor's signed distance at the lattice points: the marching-cubes
    // volume and, by its sign, the truth occupancy of the hull comparison.
    mesh::ScalarVolume volume;
    volume.dims = lat.dims;
    volume.origin = lat.Point(0, 0, 0);
    volume.voxel = lat.voxel;
    volume.values.resize(lat.size());
    tbb::parallel_for(0, lat.dims.z(), [&](int k) {
      for (int j = 0; j < lat.dims.y(); ++j) {
        for (int i = 0; i < lat.dims.x(); ++i) {
          volume.values[(static_cast<size_t>(k) * lat.dims.y() + j) * lat.dims.x() + i] =
              static_cast<float>(actor.Sdf(lat.Point(i, j, k)));
        }
      }
    });
    const std::string tag = lat.Tag();
    WriteRaw(dir / ("sdf_" + tag + ".f32"), volume.values);

    PinToCpu0();
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    // Our hull's grid corners on the lattice points: the box runs from the
    // first to the last voxel centre of Open3D's grid.
    hull::HullOptions ho;
    ho.voxel_size = lat.voxel;
    ho.bbox = hull::Box{lat.Point(0, 0, 0),
                        lat.Point(lat.dims.x() - 1, lat.dims.y() - 1, lat.dims.z() - 1)};
    hull::VisualHull vh(pinhole, ho);
    // One untimed warm-up run per kernel (first-touch allocations; the VM
    // makes fresh pages dear), as the VTK script does.
    hull::HullResult result = vh.Compute(masks);
    std::vector<double> runs;
    for (int r = 0; r < kHullRuns; ++r) {
      const auto start = Clock::now();
      result = vh.Compute(masks);
      runs.push_back(MsSince(start));
    }
    const double hull_ms = Median(runs);

    mesh::MarchingCubesOptions mco;
    mco.compute_normals = false;  // the VTK filters are run without normals too
    runs.clear();
    mesh::Mesh mc = mesh::MarchingCubes(volume, mco);
    for (int r = 0; r < kMcRuns; ++r) {
      const auto start = Clock::now();
      mc = mesh::MarchingCubes(volume, mco);
      runs.push_back(MsSince(start));
    }
    const double mc_ms = Median(runs);
    UnpinCpu();

    // Our labels of the lattice points, by the point test Compute applies.
    std::vector<uint8_t> occupancy(lat.size());
    tbb::parallel_for(0, lat.dims.z(), [&](int k) {
      for (int j = 0; j < lat.dims.y(); ++j) {
        for (int i = 0; i < lat.dims.x(); ++i) {
          occupancy[(static_cast<size_t>(k) * lat.dims.y() + j) * lat.dims.x() + i] =
              vh.IsInside(lat.Point(i, j, k).cast<float>()) ? 1 : 0;
        }
      }
    });
    WriteRaw(dir / ("ours_occ_" + tag + ".u8"), occupancy);
    mesh::WriteMeshFile(dir / ("ours_hull_" + tag + ".ply"), result.mesh);
    mesh::WriteMeshFile(dir / ("ours_mc_" + tag + ".ply"), mc);

    const Json lattice = {{"voxel_mm", voxel_mm},
                          {"voxel", lat.voxel},
                          {"origin", {lat.origin.x(), lat.origin.y(), lat.origin.z()}},
                          {"dims", {lat.dims.x(), lat.dims.y(), lat.dims.z()}}};
    hulls.push_back({{"lattice", lattice},
                     {"ms", hull_ms},
                     {"triangles", result.summary.triangles},
                     {"summary", result.summary.ToString()}});
    volumes.push_back({{"lattice", lattice},
                       {"file", "sdf_" + tag + ".f32"},
                       {"ms", mc_ms},
                       {"triangles", mc.num_triangles()},
                       {"vertices", mc.num_vertices()}});
    fmt::print(stderr, "peers_bench: {} hull {:.1f} ms, marching cubes {:.1f} ms\n", tag,
               hull_ms, mc_ms);
  }
  meta["hulls"] = hulls;
  meta["volumes"] = volumes;
  WriteJson(dir / "inputs.json", meta);
  WriteJson(dir / "ours.json", {{"segmentation", segmentation}});
  fmt::print(stderr, "peers_bench: inputs and our timings in {}\n", dir.string());
  return 0;
}

// ---------------------------------------------------------------------------
// Report.

struct Iou {
  double iou = 0;
  int64_t inside = 0;
};

Iou OccupancyIou(const std::vector<uint8_t>& a, const std::vector<float>& sdf) {
  int64_t both = 0, either = 0, inside = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool t = sdf[i] < 0, x = a[i] != 0;
    both += t && x;
    either += t || x;
    inside += x;
  }
  return {either ? static_cast<double>(both) / either : 1.0, inside};
}

mesh::Mesh ReadRawMesh(const fs::path& stem) {
  mesh::Mesh m;
  const auto p = ReadRaw<float>(stem.string() + ".pts.f32");
  const auto t = ReadRaw<int32_t>(stem.string() + ".tris.i32");
  for (size_t i = 0; i + 2 < p.size(); i += 3)
    m.positions.emplace_back(p[i], p[i + 1], p[i + 2]);
  for (size_t i = 0; i + 2 < t.size(); i += 3)
    m.triangles.emplace_back(t[i], t[i + 1], t[i + 2]);
  return m;
}

std::string Ratio(double peer_ms, double ours_ms) {
  return fmt::format("{:.2f}", peer_ms / ours_ms);
}

std::string Closed(const mesh::Mesh& m) {
  const mesh::TopologyReport t = mesh::AnalyzeTopology(m);
  if (t.IsClosedManifold()) return "closed 2-manifold";
  return fmt::format("{} boundary edges, {} non-manifold edges/vertices",
                     t.boundary_edges, t.non_manifold_edges + t.non_manifold_vertices);
}

int Report(const fs::path& dir) {
  const Json meta = ReadJson(dir / "inputs.json");
  const Json ours = ReadJson(dir / "ours.json");
  const Json o3d = ReadJson(dir / "open3d.json");
  const Json vtk = ReadJson(dir / "vtk.json");
  const mesh::Mesh truth = mesh::ReadMeshFile(dir / "truth.ply");
  // The hulls' errors reach centimetres (concavities no silhouette sees): the
  // default reach of 10 cm. Marching cubes on one volume differ by far less
  // than a voxel: 1 cm keeps the distance queries cheap.
  eval::ChamferOptions co;
  eval::ChamferOptions co_mc;
  co_mc.reach_m = 0.01;

  fmt::print(
      "Peers side by side: synthetic studio preset '{}' (13 cameras 1624x1236), seed {}, "
      "frame {}; one core each; median of runs\n",
      meta["preset"].get<std::string>(), meta["seed"].get<int>(),
      meta["frame"].get<int>());
  fmt::print("Peers: OpenCV {}, Open3D {}, VTK {}\n\n", CV_VERSION,
             o3d["open3d"].get<std::string>(), vtk["vtk"].get<std::string>());
  fmt::print(
      "| stage | ours ms | peer | peer ms | peer/ours | quality ours | quality peer |\n");
  fmt::print("|---|---:|---|---:|---:|---|---|\n");

  // Segmentation: row 0 is ours, the others the peer two ways.
  const Json& seg = ours["segmentation"];
  const double seg_ms = seg[0]["ms_per_image"];
  for (size_t i = 1; i < seg.size(); ++i) {
    const double peer_ms = seg[i]["ms_per_image"];
    fmt::print(
        "| segmentation, per 1624x1236 image | {:.2f} | {} | {:.2f} | {} | F1 {:.4f} "
        "(min {:.4f}) | F1 {:.4f} (min {:.4f}) |\n",
        seg_ms, seg[i]["name"].get<std::string>(), peer_ms, Ratio(peer_ms, seg_ms),
        seg[0]["f1_mean"].get<double>(), seg[0]["f1_min"].get<double>(),
        seg[i]["f1_mean"].get<double>(), seg[i]["f1_min"].get<double>());
  }

  // Visual hull.
  for (size_t h = 0; h < meta["hulls"].size(); ++h) {
    const Json& ours_hull = meta["hulls"][h];
    const int mm = ours_hull["lattice"]["voxel_mm"];
    const std::string tag = fmt::format("{}mm", mm);
    const Json* peer = nullptr;
    for (const Json& p : o3d["hulls"]) {
      if (p["voxel_mm"].get<int>() == mm) peer = &p;
    }
    if (!peer) continue;
    const auto sdf = ReadRaw<float>(dir / ("sdf_" + tag + ".f32"));
    const auto ours_occ = ReadRaw<uint8_t>(dir / ("ours_occ_" + tag + ".u8"));
    // Open3D's surviving voxels as grid indices -> the same lattice's labels.
    const auto idx = ReadRaw<int32_t>(dir / ("open3d_idx_" + tag + ".i32"));
    const Json& d = ours_hull["lattice"]["dims"];
    const Eigen::Vector3i dims(d[0].get<int>(), d[1].get<int>(), d[2].get<int>());
    std::vector<uint8_t> peer_occ(sdf.size(), 0);
    mesh::ScalarVolume peer_volume;
    peer_volume.dims = dims;
    const Json& o = ours_hull["lattice"]["origin"];
    const double voxel = ours_hull["lattice"]["voxel"];
    peer_volume.origin =
        Eigen::Vector3d(o[0].get<double>(), o[1].get<double>(), o[2].get<double>()) +
        Eigen::Vector3d::Constant(voxel / 2);
    peer_volume.voxel = voxel;
    peer_volume.values.assign(sdf.size(), 1.0f);
    for (size_t i = 0; i + 2 < idx.size(); i += 3) {
      const size_t at =
          (static_cast<size_t>(idx[i + 2]) * dims.y() + idx[i + 1]) * dims.x() + idx[i];
      peer_occ[at] = 1;
      peer_volume.values[at] = 0.0f;
    }
    // Open3D returns voxels, not a surface: marching cubes at iso 0.5 over
    // its labels gives it the surface a user would draw from them.
    mesh::MarchingCubesOptions mco;
    mco.iso = 0.5f;
    mco.compute_normals = false;
    const mesh::Mesh peer_mesh = mesh::MarchingCubes(peer_volume, mco);
    const mesh::Mesh ours_mesh = mesh::ReadMeshFile(dir / ("ours_hull_" + tag + ".ply"));
    const Iou ours_iou = OccupancyIou(ours_occ, sdf);
    const Iou peer_iou = OccupancyIou(peer_occ, sdf);
    const eval::ChamferReport ours_ch = eval::Chamfer(ours_mesh, truth, co);
    const eval::ChamferReport peer_ch = eval::Chamfer(peer_mesh, truth, co);
    const double ours_ms = ours_hull["ms"], peer_ms = (*peer)["ms"];
    fmt::print(
        "| visual hull {} mm ({}x{}x{} lattice, pinhole rig) | {:.1f} | Open3D "
        "create_dense + carve_silhouette x13 | {:.1f} (dense grid {:.0f}) | {} | voxel "
        "IoU {:.4f}, Chamfer {:.2f} mm (its mesh, {} tris) | voxel IoU {:.4f}, Chamfer "
        "{:.2f} mm (MC of its voxels) |\n",
        mm, dims.x(), dims.y(), dims.z(), ours_ms, peer_ms,
        (*peer)["dense_ms"].get<double>(), Ratio(peer_ms, ours_ms), ours_iou.iou,
        ours_ch.mean() * 1000, ours_hull["triangles"].get<int>(), peer_iou.iou,
        peer_ch.mean() * 1000);
  }

  // Marching cubes on the signed distance.
  for (const Json& v : meta["volumes"]) {
    const int mm = v["lattice"]["voxel_mm"];
    const std::string tag = fmt::format("{}mm", mm);
    const mesh::Mesh ours_mesh = mesh::ReadMeshFile(dir / ("ours_mc_" + tag + ".ply"));
    const eval::ChamferReport ours_ch = eval::Chamfer(ours_mesh, truth, co_mc);
    const double ours_ms = v["ms"];
    for (const Json& p : vtk["volumes"]) {
      if (p["voxel_mm"].get<int>() != mm) continue;
      const std::string filter = p["filter"];
      const mesh::Mesh peer_mesh =
          ReadRawMesh(dir / fmt::format("vtk_{}_{}", filter, tag));
      const eval::ChamferReport peer_ch = eval::Chamfer(peer_mesh, truth, co_mc);
      const eval::ChamferReport agree = eval::Chamfer(ours_mesh, peer_mesh, co_mc);
      const double peer_ms = p["ms"];
      fmt::print(
          "| marching cubes {} mm (SDF volume) | {:.1f} | VTK {} | {:.1f} | {} | {} "
          "tris, "
          "{}; to truth {:.3f} mm | {} tris, {}; to truth {:.3f} mm; ours-to-it {:.4f} "
          "mm |\n",
          mm, ours_ms, filter, peer_ms, Ratio(peer_ms, ours_ms),
          ours_mesh.num_triangles(), Closed(ours_mesh), ours_ch.mean() * 1000,
          peer_mesh.num_triangles(), Closed(peer_mesh), peer_ch.mean() * 1000,
          agree.mean() * 1000);
    }
  }
  return 0;
}

}  // namespace
}  // namespace studio4d

int main(int argc, char** argv) {
  if (argc != 3 ||
      (std::string(argv[1]) != "inputs" && std::string(argv[1]) != "report")) {
    fmt::print(stderr, "usage: peers_bench inputs|report DIR  (see bench/peers.sh)\n");
    return 2;
  }
  cv::setNumThreads(1);  // OpenCV's own threads off: the timed MOG2 is one core
  try {
    return std::string(argv[1]) == "inputs" ? studio4d::Inputs(argv[2])
                                            : studio4d::Report(argv[2]);
  } catch (const std::exception& e) {
    fmt::print(stderr, "peers_bench: {}\n", e.what());
    return 1;
  }
}
