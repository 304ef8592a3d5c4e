#include "eval/alignment/align.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "eval/alignment/transform.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/base/logging.h"
#include "io/base/progress.h"
#include "io/point_cloud.h"

namespace igev::align {
namespace fs = std::filesystem;
namespace {

// True if the PLY header declares a non-empty face element (a mesh rather than a cloud).
bool PlyHasFaces(const std::string& path) {
  std::ifstream in = OpenInputFile(path, /*binary=*/true);
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) THROW_DATA_ERROR(path) << "not a PLY file";
  for (int i = 0; i < 1000 && std::getline(in, line); ++i) {
    if (line.rfind("end_header", 0) == 0) return false;
    std::istringstream fields(line);
    std::string keyword, element;
    long long count = 0;
    if (fields >> keyword >> element >> count && keyword == "element" && element == "face") return count > 0;
  }
  THROW_DATA_ERROR(path) << "PLY header without end_header";
  return false;
}

std::string AlignedName(const std::string& path) {
  return fs::path(path).stem().string() + "_aligned.ply";
}

}  // namespace

bool AlignOptions::Check() const {
  THROW_CHECK(!model_path.empty()) << "the reconstruction's model path is required";
  THROW_CHECK(!reference_path.empty()) << "the reference cameras' path is required";
  THROW_CHECK(apply_to.empty() || !output_dir.empty()) << "apply_to needs an output folder";
  THROW_CHECK(icp_gt_path.empty() || !apply_to.empty()) << "ICP needs a point cloud in apply_to";
  std::map<std::string, std::string> outputs;
  for (const auto& path : apply_to) {
    THROW_CHECK(outputs.emplace(AlignedName(path), path).second)
        << "two apply_to files would be written to the same " << AlignedName(path);
  }
  estimation.Check();
  icp.Check();
  return true;
}

std::vector<CameraCorrespondence> MatchCameras(const io::SparseModel& model,
                                               const std::vector<ReferenceCamera>& reference,
                                               const std::string& reference_source,
                                               std::vector<std::string>* unmatched_model,
                                               std::vector<std::string>* unmatched_reference) {
  std::map<std::string, size_t> reference_by_key;
  for (size_t i = 0; i < reference.size(); ++i) {
    const std::string key = MatchKey(reference[i].name);
    const auto [it, inserted] = reference_by_key.emplace(key, i);
    if (!inserted) {
      THROW_DATA_ERROR(reference_source) << "reference cameras '" << reference[it->second].name << "' and '"
                                         << reference[i].name << "' have the same matching key '" << key << "'";
    }
  }
  std::vector<bool> used(reference.size(), false);
  std::map<std::string, std::string> model_keys;
  std::vector<CameraCorrespondence> correspondences;
  std::vector<std::string> model_missing;
  for (const auto& [id, image] : model.images) {
    const std::string key = MatchKey(image.name);
    const auto [prev, inserted] = model_keys.emplace(key, image.name);
    THROW_CHECK(inserted) << "reconstruction images '" << prev->second << "' and '" << image.name
                          << "' have the same matching key '" << key << "'";
    const auto it = reference_by_key.find(key);
    if (it == reference_by_key.end()) {
      model_missing.push_back(image.name);
      continue;
    }
    const ReferenceCamera& ref = reference[it->second];
    used[it->second] = true;
    CameraCorrespondence c;
    c.name = image.name;
    c.center_rec = image.ProjectionCenter();
    c.rotation_rec = image.R();
    c.center_ref = ref.Center();
    c.rotation_ref = ref.R;
    correspondences.push_back(std::move(c));
  }
  if (correspondences.empty()) {
    THROW_DATA_ERROR(reference_source)
        << "no image of the reconstruction (" << model.images.size() << " images, e.g. '"
        << (model.images.empty() ? std::string("-") : model.images.begin()->second.name)
        << "') matches a reference camera (" << reference.size() << ", e.g. '"
        << (reference.empty() ? std::string("-") : reference.front().name)
        << "'): names are compared by stem, with DTU's rect_NNN (1-based) = NNNNNNNN (0-based)";
  }
  if (unmatched_model != nullptr) *unmatched_model = model_missing;
  if (unmatched_reference != nullptr) {
    unmatched_reference->clear();
    for (size_t i = 0; i < reference.size(); ++i) {
      if (!used[i]) unmatched_reference->push_back(reference[i].name);
    }
  }
  return correspondences;
}

ErrorStats ComputeErrorStats(const std::vector<double>& values) {
  ErrorStats stats;
  stats.count = values.size();
  if (values.empty()) return stats;
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const size_t n = sorted.size();
  stats.median = n % 2 == 1 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  stats.max = sorted.back();
  double sum = 0;
  for (double v : sorted) sum += v;
  stats.mean = sum / static_cast<double>(n);
  return stats;
}

AlignResult AlignModelToReference(const io::SparseModel& model, const std::vector<ReferenceCamera>& reference,
                                  const std::string& reference_source, const Sim3EstimationOptions& options) {
  AlignResult result;
  result.reference_path = reference_source;
  result.num_model_images = model.images.size();
  result.num_reference_cameras = reference.size();
  const std::vector<CameraCorrespondence> correspondences =
      MatchCameras(model, reference, reference_source, &result.unmatched_model, &result.unmatched_reference);
  if (!result.unmatched_model.empty()) {
    LOG_WARNING << result.unmatched_model.size() << " reconstruction images have no reference camera (e.g. '"
                << result.unmatched_model.front() << "'); they are not used for the alignment";
  }
  LOG_INFO << "Aligning " << correspondences.size() << " cameras common to the reconstruction ("
           << model.images.size() << " images) and the reference (" << reference.size() << " cameras)";
  result.cameras = EstimateSim3(correspondences, options);
  result.transform = result.cameras.transform;
  return result;
}

AlignResult AlignReconstruction(const AlignOptions& options) {
  THROW_CHECK(options.Check());
  LogHeading("Alignment to reference cameras");
  LOG_INFO << "Options: loss " << RobustLossName(options.estimation.loss) << ", centre loss scale "
           << options.estimation.center_loss_scale << " (x scene size), rotation weight "
           << options.estimation.rotation_weight << ", outlier factor " << options.estimation.outlier_factor
           << (options.icp_gt_path.empty() ? std::string() : ", ICP against " + options.icp_gt_path);
  Timer timer;
  const io::SparseModel model = io::ReadSparseModel(options.model_path);
  const ReferenceFormat format = options.reference_format == ReferenceFormat::kAuto
                                     ? DetectReferenceFormat(options.reference_path)
                                     : options.reference_format;
  const std::vector<ReferenceCamera> reference = ReadReferenceCameras(options.reference_path, format);
  LOG_INFO << "Read " << model.images.size() << " images from " << options.model_path << " and "
           << reference.size() << " reference cameras (" << ReferenceFormatName(format) << ") from "
           << options.reference_path;

  AlignResult result = AlignModelToReference(model, reference, options.reference_path, options.estimation);
  result.model_path = options.model_path;
  result.reference_format = format;
  const Sim3& cam_sim = result.cameras.transform;
  LOG_INFO << "Sim(3): scale " << cam_sim.scale << ", " << result.cameras.num_outliers << " outlier cameras";

  // Load the products first so that ICP can refine the transform before anything is written.
  struct Product {
    std::string path;
    bool is_mesh = false;
    io::PointCloud cloud;
    io::TriangleMesh mesh;
  };
  std::vector<Product> products;
  for (const auto& path : options.apply_to) {
    Product product;
    product.path = path;
    product.is_mesh = PlyHasFaces(path);
    if (product.is_mesh) {
      product.mesh = io::ReadTriangleMeshPly(path);
      TransformTriangleMesh(cam_sim, &product.mesh);
    } else {
      product.cloud = io::ReadPointCloudPly(path);
      TransformPointCloud(cam_sim, &product.cloud);
    }
    products.push_back(std::move(product));
  }

  if (!options.icp_gt_path.empty()) {
    const auto cloud = std::find_if(products.begin(), products.end(), [](const Product& p) { return !p.is_mesh; });
    THROW_CHECK(cloud != products.end()) << "ICP needs a point cloud (not a mesh) among the apply_to files";
    const io::PointCloud gt = io::ReadPointCloudPly(options.icp_gt_path);
    result.icp = RefineIcpPointToPlane(cloud->cloud, gt, options.icp);
    result.has_icp = true;
    if (result.icp.accepted) {
      Sim3 rigid;
      rigid.rotation = result.icp.rigid.topLeftCorner<3, 3>();
      rigid.translation = result.icp.rigid.topRightCorner<3, 1>();
      result.transform = rigid * cam_sim;
      for (auto& product : products) {
        if (product.is_mesh) {
          TransformTriangleMesh(rigid, &product.mesh);
        } else {
          TransformPointCloud(rigid, &product.cloud);
        }
      }
    }
  }

  if (!options.output_dir.empty()) {
    CreateDirs(options.output_dir);
    if (options.write_model) {
      io::SparseModel aligned = model;
      TransformSparseModel(result.transform, &aligned);
      const std::string dir = JoinPath(options.output_dir, "sparse");
      CreateDirs(dir);
      io::WriteSparseModelBinary(dir, aligned);
      result.written_files.push_back(dir);
    }
    for (const auto& product : products) {
      const std::string out = JoinPath(options.output_dir, AlignedName(product.path));
      if (product.is_mesh) {
        io::WriteTriangleMeshPly(out, product.mesh);
      } else {
        io::WritePointCloudPly(out, product.cloud);
      }
      result.written_files.push_back(out);
    }
    const std::string json_path = JoinPath(options.output_dir, "alignment.json");
    const std::string md_path = JoinPath(options.output_dir, "alignment.md");
    result.written_files.push_back(json_path);
    result.written_files.push_back(md_path);
    const std::string json = AlignmentReportJson(result);
    const std::string markdown = AlignmentReportMarkdown(result);
    WriteFileAtomically(json_path, [&](std::ostream& out) { out << json << "\n"; }, /*binary=*/false);
    WriteFileAtomically(md_path, [&](std::ostream& out) { out << markdown; }, /*binary=*/false);
  }
  LOG_INFO << "Alignment done in " << timer.ElapsedSeconds() << " s";
  return result;
}

}  // namespace igev::align
