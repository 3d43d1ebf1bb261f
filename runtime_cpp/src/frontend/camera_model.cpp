#include "hvio/frontend/camera_model.h"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "hvio/core/errors.h"

namespace hvio::frontend {

DistortionModel distortionModelFromString(const std::string& name, const std::string& where) {
  if (name == "none") return DistortionModel::kNone;
  if (name == "radtan") return DistortionModel::kRadtan;
  if (name == "equidistant") return DistortionModel::kEquidistant;
  throw InputError(where + ": distortion model '" + name + "' is not one of none, radtan, equidistant");
}

std::string toString(DistortionModel model) {
  switch (model) {
    case DistortionModel::kRadtan:
      return "radtan";
    case DistortionModel::kEquidistant:
      return "equidistant";
    default:
      return "none";
  }
}

void CameraCalibration::validate() const {
  if (width <= 0 || height <= 0) {
    throw InputError("camera " + name + ": resolution " + std::to_string(width) + "x" + std::to_string(height) +
                     " is not positive");
  }
  if (!(fx > 0 && fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    throw InputError("camera " + name + ": focal lengths fx=" + std::to_string(fx) + ", fy=" + std::to_string(fy) +
                     " must be finite and > 0");
  }
  for (double d : distortion) {
    if (!std::isfinite(d)) throw InputError("camera " + name + ": a distortion coefficient is not finite");
  }
  const Eigen::Matrix3d R = T_b_c.topLeftCorner<3, 3>();
  const bool last_row = T_b_c.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9);
  if (!last_row || !(R * R.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-5) || R.determinant() < 0) {
    throw InputError("camera " + name + ": T_b_c is not a rigid 4x4 transform");
  }
}

Eigen::Isometry3d StereoCalibration::T_c0_c1() const {
  Eigen::Isometry3d T_b_c0(left.T_b_c), T_b_c1(right.T_b_c);
  return T_b_c0.inverse() * T_b_c1;
}

CameraModel::CameraModel(CameraCalibration calib) : calib_(std::move(calib)) { calib_.validate(); }

namespace {

// Radial-tangential distortion of a normalised point and its 2x2 Jacobian.
cv::Point2d radtan(const std::array<double, 4>& d, double x, double y, Eigen::Matrix2d* J) {
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3];
  const double r2 = x * x + y * y;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  const double xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
  if (J) {
    const double dr_dx = (k1 + 2.0 * k2 * r2) * 2.0 * x;
    const double dr_dy = (k1 + 2.0 * k2 * r2) * 2.0 * y;
    (*J)(0, 0) = radial + x * dr_dx + 2.0 * p1 * y + 6.0 * p2 * x;
    (*J)(0, 1) = x * dr_dy + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 0) = y * dr_dx + 2.0 * p1 * x + 2.0 * p2 * y;
    (*J)(1, 1) = radial + y * dr_dy + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return {xd, yd};
}

// Kannala-Brandt: theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
double thetaD(const std::array<double, 4>& k, double theta, double* dthd_dtheta) {
  const double t2 = theta * theta, t4 = t2 * t2, t6 = t4 * t2, t8 = t4 * t4;
  if (dthd_dtheta) *dthd_dtheta = 1.0 + 3.0 * k[0] * t2 + 5.0 * k[1] * t4 + 7.0 * k[2] * t6 + 9.0 * k[3] * t8;
  return theta * (1.0 + k[0] * t2 + k[1] * t4 + k[2] * t6 + k[3] * t8);
}

}  // namespace

cv::Point2d CameraModel::distortNormalised(const cv::Point2d& xy) const {
  cv::Point2d xd = xy;
  if (calib_.distortion_model == DistortionModel::kRadtan) {
    xd = radtan(calib_.distortion, xy.x, xy.y, nullptr);
  } else if (calib_.distortion_model == DistortionModel::kEquidistant) {
    const double r = std::hypot(xy.x, xy.y);
    const double scale = r > 1e-12 ? thetaD(calib_.distortion, std::atan(r), nullptr) / r : 1.0;
    xd = xy * scale;
  }
  return {calib_.fx * xd.x + calib_.cx, calib_.fy * xd.y + calib_.cy};
}

bool CameraModel::undistortToNormalised(const cv::Point2d& uv, cv::Point2d* xy) const {
  const double xd = (uv.x - calib_.cx) / calib_.fx, yd = (uv.y - calib_.cy) / calib_.fy;
  if (!std::isfinite(xd) || !std::isfinite(yd)) return false;
  if (calib_.distortion_model == DistortionModel::kNone) {
    *xy = {xd, yd};
    return true;
  }
  if (calib_.distortion_model == DistortionModel::kRadtan) {
    // Gauss-Newton on distort(x) = xd; a fixed-point iteration diverges at strong distortion.
    Eigen::Vector2d x(xd, yd);
    for (int it = 0; it < 30; ++it) {
      Eigen::Matrix2d J;
      const cv::Point2d f = radtan(calib_.distortion, x[0], x[1], &J);
      const Eigen::Vector2d r(f.x - xd, f.y - yd);
      if (r.squaredNorm() < 1e-24) break;
      if (std::abs(J.determinant()) < 1e-12) return false;
      x -= J.inverse() * r;
    }
    const cv::Point2d f = radtan(calib_.distortion, x[0], x[1], nullptr);
    if (!(std::hypot(f.x - xd, f.y - yd) < 1e-9)) return false;  // no convergence / fold-over
    *xy = {x[0], x[1]};
    return true;
  }
  // Equidistant: Newton on theta for theta_d(theta) = |xd|.
  const double rd = std::hypot(xd, yd);
  if (rd < 1e-12) {
    *xy = {xd, yd};
    return true;
  }
  double theta = rd;
  for (int it = 0; it < 30; ++it) {
    double deriv = 0.0;
    const double f = thetaD(calib_.distortion, theta, &deriv) - rd;
    if (std::abs(f) < 1e-14) break;
    if (!(std::abs(deriv) > 1e-12)) return false;
    theta -= f / deriv;
  }
  if (!(theta >= 0.0 && theta < M_PI / 2 - 1e-6) ||
      !(std::abs(thetaD(calib_.distortion, theta, nullptr) - rd) < 1e-9)) {
    return false;
  }
  const double r = std::tan(theta);
  *xy = {xd * r / rd, yd * r / rd};
  return true;
}

bool CameraModel::project(const Eigen::Vector3d& p_c, cv::Point2d* uv) const {
  if (!(p_c.z() > 1e-12)) return false;
  *uv = distortNormalised({p_c.x() / p_c.z(), p_c.y() / p_c.z()});
  return std::isfinite(uv->x) && std::isfinite(uv->y);
}

bool CameraModel::unproject(const cv::Point2d& uv, Eigen::Vector3d* bearing_c) const {
  cv::Point2d xy;
  if (!undistortToNormalised(uv, &xy)) return false;
  *bearing_c = Eigen::Vector3d(xy.x, xy.y, 1.0).normalized();
  return true;
}

std::vector<cv::Point2d> CameraModel::undistortPoints(const std::vector<cv::Point2f>& uv) const {
  std::vector<cv::Point2d> out(uv.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (size_t i = 0; i < uv.size(); ++i) {
    if (!undistortToNormalised(uv[i], &out[i])) out[i] = {nan, nan};
  }
  return out;
}

}  // namespace hvio::frontend
