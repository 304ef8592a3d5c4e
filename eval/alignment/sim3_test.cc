#include "eval/alignment/sim3.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/base/check.h"

namespace igev::align {
namespace {

Eigen::Matrix3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  // World-to-camera rotation of a camera at `center` looking at `target` (z forward, y down).
  const Eigen::Vector3d z = (target - center).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return R;
}

Eigen::Matrix3d SmallRotation(std::mt19937& rng, double sigma_rad) {
  std::normal_distribution<double> n(0, sigma_rad);
  const Eigen::Vector3d w(n(rng), n(rng), n(rng));
  const double angle = w.norm();
  return angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

Sim3 KnownTransform() {
  Sim3 t;
  t.scale = 3.7;
  t.rotation = Eigen::AngleAxisd(1.1, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  t.translation = Eigen::Vector3d(0.4, -2.0, 5.5);
  return t;
}

// A ring of cameras (radius 1, reference frame) looking at the origin; the reconstruction frame is
// the known transform's inverse image, with Gaussian noise on centres (in reference units) and
// rotations, and two gross outliers (indices 3 and 11).
std::vector<CameraCorrespondence> MakeScene(const Sim3& rec_to_ref, double center_sigma, double angle_sigma_rad,
                                            bool outliers, int num_cameras = 20) {
  std::mt19937 rng(42);
  std::normal_distribution<double> n(0, 1);
  const Sim3 ref_to_rec = rec_to_ref.Inverse();
  std::vector<CameraCorrespondence> cameras;
  for (int i = 0; i < num_cameras; ++i) {
    const double phi = 2 * M_PI * i / num_cameras;
    CameraCorrespondence c;
    c.name = "view" + std::to_string(i);
    c.center_ref = Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.3 * std::sin(3 * phi));
    c.rotation_ref = LookAt(c.center_ref, Eigen::Vector3d::Zero());
    Eigen::Vector3d noisy_ref = c.center_ref + center_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
    Eigen::Matrix3d noisy_rot = SmallRotation(rng, angle_sigma_rad) * c.rotation_ref;
    if (outliers && (i == 3 || i == 11)) {
      noisy_ref += Eigen::Vector3d(0.25, -0.3, 0.2);
      noisy_rot = SmallRotation(rng, 0.3) * noisy_rot;
    }
    c.center_rec = ref_to_rec.Apply(noisy_ref);
    // Aligned rotation R_rec R^T must equal the reference one.
    c.rotation_rec = noisy_rot * rec_to_ref.rotation;
    cameras.push_back(c);
  }
  return cameras;
}

double RotationErrorDeg(const Sim3& a, const Sim3& b) { return RotationAngleDeg(a.rotation, b.rotation); }

TEST(Sim3, MatrixInverseAndComposition) {
  const Sim3 t = KnownTransform();
  const Eigen::Vector3d p(0.2, -1.3, 4.0);
  EXPECT_LT((t.Inverse().Apply(t.Apply(p)) - p).norm(), 1e-12);
  EXPECT_LT(((t * t.Inverse()).Matrix() - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  const Eigen::Vector4d ph = t.Matrix() * p.homogeneous();
  EXPECT_LT((ph.head<3>() - t.Apply(p)).norm(), 1e-12);
  const Sim3 back = Sim3::FromMatrix(t.Matrix());
  EXPECT_NEAR(back.scale, t.scale, 1e-12);
  EXPECT_LT((back.rotation - t.rotation).norm(), 1e-12);
  Eigen::Matrix4d bad = t.Matrix();
  bad(0, 0) *= 2;
  EXPECT_THROW(Sim3::FromMatrix(bad), Error);
  bad = t.Matrix();
  bad.row(0) *= -1;  // a reflection
  EXPECT_THROW(Sim3::FromMatrix(bad), Error);
}

TEST(Sim3, UmeyamaExactOnNoiseFreeData) {
  const Sim3 truth = KnownTransform();
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& c : MakeScene(truth, 0, 0, false)) {
    src.push_back(c.center_rec);
    dst.push_back(c.center_ref);
  }
  const Sim3 est = EstimateSim3Umeyama(src, dst);
  EXPECT_NEAR(est.scale, truth.scale, 1e-9);
  EXPECT_LT(RotationErrorDeg(est, truth), 1e-7);
  EXPECT_LT((est.translation - truth.translation).norm(), 1e-9);
}

TEST(Sim3, RecoversKnownTransformWithNoiseAndFlagsTwoOutliers) {
  const Sim3 truth = KnownTransform();
  const double sigma = 0.003;  // 0.3% of the ring radius
  const auto cameras = MakeScene(truth, sigma, 0.2 * M_PI / 180, true);
  const Sim3EstimationResult result = EstimateSim3(cameras);
  ASSERT_TRUE(result.refined) << result.solver_summary;
  EXPECT_NEAR(result.scene_size, 1.0, 0.1);

  // Within the noise: with 18 inliers of sigma 0.003 per axis, the centroid is known to ~0.001 and
  // the scale to ~0.1%; the bounds below leave about 3x margin.
  EXPECT_NEAR(result.transform.scale / truth.scale, 1.0, 0.003);
  EXPECT_LT(RotationErrorDeg(result.transform, truth), 0.2);
  // Compare the translation through the image of the ring's centre (reference units).
  const Eigen::Vector3d center_rec = truth.Inverse().Apply(Eigen::Vector3d::Zero());
  EXPECT_LT((result.transform.Apply(center_rec)).norm(), 0.004);

  ASSERT_EQ(result.errors.size(), cameras.size());
  EXPECT_EQ(result.num_outliers, 2);
  for (size_t i = 0; i < result.errors.size(); ++i) {
    const bool expected = i == 3 || i == 11;
    EXPECT_EQ(result.errors[i].outlier, expected) << result.errors[i].name << " centre error "
                                                  << result.errors[i].center_error << " angle "
                                                  << result.errors[i].angular_error_deg;
    if (!expected) {
      EXPECT_LT(result.errors[i].center_error, 5 * sigma * std::sqrt(3.0));
      EXPECT_LT(result.errors[i].angular_error_deg, 1.0);
    } else {
      EXPECT_GT(result.errors[i].center_error, 0.3);
    }
  }

  // The plain least-squares (Umeyama on all cameras) is pulled by the outliers; the robust result
  // must be closer to the truth.
  std::vector<Eigen::Vector3d> src, dst;
  for (const auto& c : cameras) {
    src.push_back(c.center_rec);
    dst.push_back(c.center_ref);
  }
  const Sim3 plain = EstimateSim3Umeyama(src, dst);
  EXPECT_GT(std::abs(plain.scale / truth.scale - 1), std::abs(result.transform.scale / truth.scale - 1));
  EXPECT_GT(plain.Apply(center_rec).norm(), result.transform.Apply(center_rec).norm());
}

TEST(Sim3, HuberAndCentresOnlyAlsoWork) {
  const Sim3 truth = KnownTransform();
  const auto cameras = MakeScene(truth, 0.002, 0.1 * M_PI / 180, true);
  Sim3EstimationOptions options;
  options.loss = RobustLoss::kHuber;
  options.rotation_weight = 0;
  const Sim3EstimationResult result = EstimateSim3(cameras, options);
  EXPECT_NEAR(result.transform.scale / truth.scale, 1.0, 0.003);
  EXPECT_LT(RotationErrorDeg(result.transform, truth), 0.2);
  EXPECT_EQ(result.num_outliers, 2);
}

TEST(Sim3, NoiseFreeDataHasNoOutliers) {
  const Sim3EstimationResult result = EstimateSim3(MakeScene(KnownTransform(), 0, 0, false));
  EXPECT_EQ(result.num_outliers, 0);
  for (const auto& e : result.errors) {
    EXPECT_LT(e.center_error, 1e-8);
    EXPECT_LT(e.angular_error_deg, 1e-5);
  }
}

TEST(Sim3, FewerThanThreeCamerasIsAnError) {
  auto cameras = MakeScene(KnownTransform(), 0, 0, false);
  cameras.resize(2);
  try {
    EstimateSim3(cameras);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("at least 3"), std::string::npos) << e.what();
  }
}

TEST(Sim3, CollinearCentresAreAnError) {
  auto cameras = MakeScene(KnownTransform(), 0, 0, false, 6);
  for (size_t i = 0; i < cameras.size(); ++i) {
    cameras[i].center_ref = Eigen::Vector3d(0.5 * i, 1.0 * i, -0.2 * i);
    cameras[i].center_rec = Eigen::Vector3d(1.0 * i, 2.0 * i, 1e-9 * (i % 2));
  }
  try {
    EstimateSim3(cameras);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("collinear"), std::string::npos) << e.what();
  }
  // Coincident centres as well.
  for (auto& c : cameras) c.center_rec = Eigen::Vector3d(1, 2, 3);
  EXPECT_THROW(EstimateSim3(cameras), Error);
}

TEST(Sim3, SceneSizeAndNonCollinearity) {
  std::vector<Eigen::Vector3d> ring;
  for (int i = 0; i < 8; ++i) ring.emplace_back(2 * std::cos(i * M_PI / 4), 2 * std::sin(i * M_PI / 4), 7);
  EXPECT_NEAR(SceneSize(ring), 2.0, 1e-12);
  EXPECT_NEAR(NonCollinearity(ring), 1.0, 1e-9);
  std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}};
  EXPECT_LT(NonCollinearity(line), 1e-12);
  EXPECT_THROW(RobustLossFromName("tukey"), Error);
  EXPECT_EQ(RobustLossFromName(RobustLossName(RobustLoss::kHuber)), RobustLoss::kHuber);
}

}  // namespace
}  // namespace igev::align
