#include "eval/alignment/align.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <random>

#include "eval/alignment/transform.h"
#include "io/base/check.h"
#include "io/base/file_util.h"
#include "io/point_cloud.h"
#include "tests/testing.h"

namespace igev::align {
namespace {

Sim3 KnownTransform() {
  Sim3 t;
  t.scale = 0.42;
  t.rotation = Eigen::AngleAxisd(-2.0, Eigen::Vector3d(0.1, 0.9, -0.4).normalized()).toRotationMatrix();
  t.translation = Eigen::Vector3d(-1.0, 0.25, 3.0);
  return t;
}

Eigen::Matrix3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return R;
}

// Reference: a ring of `n` cameras (radius 0.5, Middlebury-like units) looking at the origin.
std::vector<ReferenceCamera> MakeReference(int n, const std::string& prefix = "view") {
  std::vector<ReferenceCamera> cameras;
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * M_PI * i / n;
    const Eigen::Vector3d c(0.5 * std::cos(phi), 0.5 * std::sin(phi), 0.1 + 0.05 * std::cos(2 * phi));
    ReferenceCamera cam;
    char name[64];
    std::snprintf(name, sizeof(name), "%s%04d.png", prefix.c_str(), i + 1);
    cam.name = name;
    cam.K << 500, 0, 320, 0, 500, 240, 0, 0, 1;
    cam.R = LookAt(c, Eigen::Vector3d::Zero());
    cam.t = -cam.R * c;
    cameras.push_back(cam);
  }
  return cameras;
}

// The reconstruction: the reference seen through rec_to_ref^{-1}, with centre noise (reference
// units), plus a few 3-D points with tracks so that the model validates.
io::SparseModel MakeModel(const std::vector<ReferenceCamera>& reference, const Sim3& rec_to_ref,
                          double center_sigma) {
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, center_sigma);
  const Sim3 ref_to_rec = rec_to_ref.Inverse();
  io::SparseModel model;
  io::Camera camera;
  camera.camera_id = 1;
  camera.model_id = static_cast<int>(io::CameraModelId::kPinhole);
  camera.width = 640;
  camera.height = 480;
  camera.params = {500, 500, 320, 240};
  model.cameras[1] = camera;
  for (size_t i = 0; i < reference.size(); ++i) {
    io::Image image;
    image.image_id = static_cast<io::image_t>(i + 1);
    image.camera_id = 1;
    image.name = reference[i].name;
    Eigen::Vector3d c_ref = reference[i].Center();
    if (center_sigma > 0) c_ref += Eigen::Vector3d(n(rng), n(rng), n(rng));
    const Eigen::Matrix3d R = reference[i].R * rec_to_ref.rotation;
    const Eigen::Vector3d c = ref_to_rec.Apply(c_ref);
    const Eigen::Quaterniond q(R);
    image.qvec = Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
    image.tvec = -R * c;
    model.images[image.image_id] = image;
  }
  for (int k = 0; k < 5; ++k) {
    io::Point3D p;
    p.point3D_id = k + 1;
    p.xyz = ref_to_rec.Apply(Eigen::Vector3d(0.02 * k, -0.01 * k, 0.03));
    model.points3D[p.point3D_id] = p;
  }
  return model;
}

void WritePar(const std::string& path, const std::vector<ReferenceCamera>& cameras) {
  std::ofstream out(path);
  out << cameras.size() << "\n" << std::setprecision(17);
  for (const auto& c : cameras) {
    out << c.name;
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) out << " " << c.K(r, k);
    for (int r = 0; r < 3; ++r)
      for (int k = 0; k < 3; ++k) out << " " << c.R(r, k);
    out << " " << c.t.x() << " " << c.t.y() << " " << c.t.z() << "\n";
  }
}

TEST(MatchCameras, NoCommonNamesIsADataError) {
  const auto reference = MakeReference(8, "view");
  const io::SparseModel model = MakeModel(MakeReference(8, "other"), KnownTransform(), 0);
  try {
    MatchCameras(model, reference, "ref_par.txt");
    FAIL() << "expected a DataError";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("ref_par.txt"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("no image of the reconstruction"), std::string::npos) << e.what();
  }
}

TEST(MatchCameras, ReportsUnmatchedAndDuplicateKeys) {
  auto reference = MakeReference(8);
  io::SparseModel model = MakeModel(reference, KnownTransform(), 0);
  model.images.erase(2);
  reference.pop_back();
  std::vector<std::string> unmatched_model, unmatched_reference;
  const auto matched = MatchCameras(model, reference, "ref", &unmatched_model, &unmatched_reference);
  EXPECT_EQ(matched.size(), 6u);
  ASSERT_EQ(unmatched_model.size(), 1u);
  EXPECT_EQ(unmatched_model[0], "view0008.png");
  ASSERT_EQ(unmatched_reference.size(), 1u);
  EXPECT_EQ(unmatched_reference[0], "view0002.png");
  reference[1].name = "view0001.jpg";  // same stem as reference[0]
  EXPECT_THROW(MatchCameras(model, reference, "ref"), DataError);
}

TEST(AlignModelToReference, RecoversTransformAndRejectsTooFewCameras) {
  const Sim3 truth = KnownTransform();
  const auto reference = MakeReference(16);
  const AlignResult result = AlignModelToReference(MakeModel(reference, truth, 0.001), reference, "ref");
  EXPECT_NEAR(result.transform.scale / truth.scale, 1.0, 0.005);
  EXPECT_LT(RotationAngleDeg(result.transform.rotation, truth.rotation), 0.3);
  EXPECT_EQ(result.cameras.num_outliers, 0);
  EXPECT_EQ(result.cameras.errors.size(), 16u);
  const ErrorStats stats = [&] {
    std::vector<double> e;
    for (const auto& c : result.cameras.errors) e.push_back(c.center_error);
    return ComputeErrorStats(e);
  }();
  EXPECT_LT(stats.median, 0.005);
  EXPECT_GT(stats.median, 0.0001);  // the noise is there

  io::SparseModel two = MakeModel(reference, truth, 0);
  while (two.images.size() > 2) two.images.erase(two.images.begin());
  EXPECT_THROW(AlignModelToReference(two, reference, "ref"), Error);
}

TEST(Transform, SparseModelKeepsProjectionsAndMovesCentres) {
  const Sim3 truth = KnownTransform();
  const auto reference = MakeReference(6);
  io::SparseModel model = MakeModel(reference, truth, 0);
  const io::SparseModel original = model;
  TransformSparseModel(truth, &model);
  for (const auto& [id, image] : model.images) {
    const io::Image& before = original.images.at(id);
    EXPECT_LT((image.ProjectionCenter() - reference[id - 1].Center()).norm(), 1e-12);
    EXPECT_NEAR(image.qvec.norm(), 1.0, 1e-12);
    for (const auto& [pid, point] : model.points3D) {
      const Eigen::Vector3d a = before.R() * original.points3D.at(pid).xyz + before.tvec;
      const Eigen::Vector3d b = image.R() * point.xyz + image.tvec;
      EXPECT_LT((a.hnormalized() - b.hnormalized()).norm(), 1e-12);
      EXPECT_NEAR(b.z() / a.z(), truth.scale, 1e-9);
    }
  }
}

TEST(Transform, PointCloudAndMesh) {
  Sim3 t = KnownTransform();
  io::PointCloud cloud;
  cloud.points = {Eigen::Vector3f(1, 2, 3), Eigen::Vector3f(-1, 0, 0.5f)};
  cloud.normals = {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(1, 0, 0)};
  io::PointCloud moved = cloud;
  TransformPointCloud(t, &moved);
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_LT((moved.points[i].cast<double>() - t.Apply(cloud.points[i].cast<double>())).norm(), 1e-5);
    EXPECT_LT((moved.normals[i].cast<double>() - t.rotation * cloud.normals[i].cast<double>()).norm(), 1e-6);
  }
  io::TriangleMesh mesh;
  mesh.vertices = cloud.points;
  mesh.vertices.emplace_back(0, 1, 0);
  mesh.triangles = {Eigen::Vector3i(0, 1, 2)};
  TransformTriangleMesh(t, &mesh);
  EXPECT_LT((mesh.vertices[2].cast<double>() - t.Apply(Eigen::Vector3d(0, 1, 0))).norm(), 1e-5);
  EXPECT_EQ(mesh.triangles[0], Eigen::Vector3i(0, 1, 2));
}

// Points on the surface of an axis-aligned box: three families of planes fix a rigid motion for
// point-to-plane ICP.
io::PointCloud BoxSurface(double half, int n) {
  io::PointCloud cloud;
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign : {-1, 1}) {
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          Eigen::Vector3d p;
          p[axis] = sign * half;
          p[(axis + 1) % 3] = -half + 2 * half * i / n;
          p[(axis + 2) % 3] = -half + 2 * half * j / n;
          cloud.points.push_back(p.cast<float>());
        }
      }
    }
  }
  return cloud;
}

TEST(Icp, PointToPlaneRecoversASmallRigidOffset) {
  const io::PointCloud gt = BoxSurface(0.1, 40);
  Sim3 offset;
  offset.rotation = Eigen::AngleAxisd(1.5 * M_PI / 180, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  offset.translation = Eigen::Vector3d(0.003, -0.002, 0.001);
  io::PointCloud source = BoxSurface(0.1, 33);  // different sampling: no exact point pairs
  TransformPointCloud(offset, &source);
  IcpOptions options;
  options.max_correspondence_distance = 0.01;
  const IcpResult result = RefineIcpPointToPlane(source, gt, options);
  ASSERT_TRUE(result.accepted);
  EXPECT_GT(result.fitness, 0.95);
  EXPECT_LT(result.rmse, result.initial_rmse);
  // rigid should undo the offset.
  const Eigen::Matrix4d residual = result.rigid * offset.Matrix();
  EXPECT_LT(RotationAngleDeg(residual.topLeftCorner<3, 3>(), Eigen::Matrix3d::Identity()), 0.05);
  const Eigen::Vector3d residual_translation = residual.topRightCorner<3, 1>();
  EXPECT_LT(residual_translation.norm(), 2e-4);
  EXPECT_THROW(RefineIcpPointToPlane(io::PointCloud(), gt, options), Error);
}

TEST(AlignReconstruction, EndToEndWithFiles) {
  const std::string dir = testing::CreateTestDir("align_e2e");
  const Sim3 truth = KnownTransform();
  auto reference = MakeReference(20);
  io::SparseModel model = MakeModel(reference, truth, 0.0005);
  // Two outlier cameras in the reconstruction.
  for (io::image_t id : {4u, 15u}) {
    io::Image& image = model.images.at(id);
    const Eigen::Vector3d c = image.ProjectionCenter() + Eigen::Vector3d(0.3, 0.1, -0.2);
    image.tvec = -image.R() * c;
  }
  const std::string model_dir = JoinPath(dir, "ws/sparse/0");
  CreateDirs(model_dir);
  io::WriteSparseModelBinary(model_dir, model);
  const std::string par = JoinPath(dir, "scene_par.txt");
  WritePar(par, reference);

  // A "fused" cloud in the reconstruction frame and its ground truth in the reference frame.
  const io::PointCloud gt = BoxSurface(0.1, 30);
  io::PointCloud fused = gt;
  TransformPointCloud(truth.Inverse(), &fused);
  const std::string fused_path = JoinPath(dir, "ws/fused.ply");
  const std::string gt_path = JoinPath(dir, "gt.ply");
  io::WritePointCloudPly(fused_path, fused);
  io::WritePointCloudPly(gt_path, gt);
  // A mesh (a PLY with faces) in the reconstruction frame.
  io::TriangleMesh mesh;
  for (const Eigen::Vector3d& v : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.1, 0, 0), Eigen::Vector3d(0, 0.1, 0)}) {
    mesh.vertices.push_back(truth.Inverse().Apply(v).cast<float>());
  }
  mesh.triangles = {Eigen::Vector3i(0, 1, 2)};
  const std::string mesh_path = JoinPath(dir, "ws/mesh.ply");
  io::WriteTriangleMeshPly(mesh_path, mesh);

  AlignOptions options;
  options.model_path = JoinPath(dir, "ws");
  options.reference_path = par;
  options.apply_to = {fused_path, mesh_path};
  options.output_dir = JoinPath(dir, "out");
  options.icp_gt_path = gt_path;
  options.icp.max_correspondence_distance = 0.01;
  const AlignResult result = AlignReconstruction(options);
  EXPECT_EQ(result.reference_format, ReferenceFormat::kMiddleburyPar);
  EXPECT_EQ(result.cameras.num_outliers, 2);
  EXPECT_TRUE(result.cameras.errors[3].outlier);
  EXPECT_TRUE(result.cameras.errors[14].outlier);
  EXPECT_NEAR(result.transform.scale / truth.scale, 1.0, 0.005);
  ASSERT_TRUE(result.has_icp);
  EXPECT_TRUE(result.icp.accepted);

  // The aligned cloud lies on the ground truth.
  const io::PointCloud aligned = io::ReadPointCloudPly(JoinPath(options.output_dir, "fused_aligned.ply"));
  ASSERT_EQ(aligned.size(), gt.size());
  double max_error = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    max_error = std::max(max_error, static_cast<double>((aligned.points[i] - gt.points[i]).norm()));
  }
  EXPECT_LT(max_error, 0.002);

  const io::TriangleMesh aligned_mesh = io::ReadTriangleMeshPly(JoinPath(options.output_dir, "mesh_aligned.ply"));
  ASSERT_EQ(aligned_mesh.triangles.size(), 1u);
  EXPECT_LT((aligned_mesh.vertices[1] - Eigen::Vector3f(0.1f, 0, 0)).norm(), 0.002);

  // The aligned model's inlier cameras sit on the reference ones.
  const io::SparseModel aligned_model = io::ReadSparseModel(JoinPath(options.output_dir, "sparse"));
  ASSERT_EQ(aligned_model.images.size(), model.images.size());
  for (const auto& [id, image] : aligned_model.images) {
    if (id == 4 || id == 15) continue;
    EXPECT_LT((image.ProjectionCenter() - reference[id - 1].Center()).norm(), 0.005) << image.name;
  }

  // The JSON report parses and agrees with the result.
  std::ifstream json_in(JoinPath(options.output_dir, "alignment.json"));
  const nlohmann::json report = nlohmann::json::parse(json_in);
  EXPECT_EQ(report["num_matched"].get<int>(), 20);
  EXPECT_EQ(report["num_outliers"].get<int>(), 2);
  EXPECT_EQ(report["outliers"][0].get<std::string>(), "view0004.png");
  EXPECT_NEAR(report["transform"]["scale"].get<double>(), result.transform.scale, 1e-12);
  EXPECT_LT(report["center_error"]["inliers"]["median"].get<double>(), 0.002);
  EXPECT_TRUE(report["icp"]["accepted"].get<bool>());
  const std::string md = ReadFileText(JoinPath(options.output_dir, "alignment.md"));
  EXPECT_NE(md.find("| view0004.png |"), std::string::npos);
  EXPECT_NE(md.find("| scale |"), std::string::npos);
}

TEST(AlignReconstruction, BadOptionsAndInputs) {
  AlignOptions options;
  EXPECT_THROW(options.Check(), Error);
  options.model_path = "/nonexistent/model";
  options.reference_path = "/nonexistent/ref_par.txt";
  options.apply_to = {"a.ply"};
  EXPECT_THROW(options.Check(), Error);  // apply_to without output_dir
  options.apply_to.clear();
  EXPECT_THROW(AlignReconstruction(options), DataError);
}

}  // namespace
}  // namespace igev::align
