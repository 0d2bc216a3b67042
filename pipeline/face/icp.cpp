#include "pipeline/face/icp.h"

#include <algorithm>
#include <cerrno>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <flann/flann.hpp>

namespace facekiosk::pipeline {

struct NearestReference::Flann {
	std::vector<float> data;
	flann::Matrix<float> matrix;
	std::unique_ptr<flann::Index<flann::L2_Simple<float>>> index;
};

NearestReference::NearestReference() : flann_(std::make_unique<Flann>()) {}
NearestReference::~NearestReference() = default;

int NearestReference::build(std::span<const Eigen::Vector3f> points, const IcpOptions &options)
{
	if (points.empty())
		return -EINVAL;
	points_.assign(points.begin(), points.end());
	flann_->data.resize(points_.size() * 3);
	for (size_t i = 0; i < points_.size(); ++i)
		for (int k = 0; k < 3; ++k)
			flann_->data[3 * i + k] = points_[i][k];
	flann_->matrix = flann::Matrix<float>(flann_->data.data(), points_.size(), 3);
	flann_->index = std::make_unique<flann::Index<flann::L2_Simple<float>>>(flann_->matrix,
										flann::KDTreeSingleIndexParams(12));
	flann_->index->buildIndex();
	/* Normals by PCA of the nearest neighbours (for the point-to-plane step), oriented towards -z. */
	{
		const int k = std::max(3, std::min(options.normalNeighbours, int(points_.size())));
		std::vector<int> nn(points_.size() * size_t(k));
		std::vector<float> nd(points_.size() * size_t(k));
		flann::Matrix<int> ni(nn.data(), points_.size(), size_t(k));
		flann::Matrix<float> ndm(nd.data(), points_.size(), size_t(k));
		flann_->index->knnSearch(flann_->matrix, ni, ndm, size_t(k), flann::SearchParams(-1));
		normals_.resize(points_.size());
		for (size_t i = 0; i < points_.size(); ++i) {
			Eigen::Vector3f mean = Eigen::Vector3f::Zero();
			for (int j = 0; j < k; ++j)
				mean += points_[size_t(nn[i * k + j])];
			mean /= float(k);
			Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
			for (int j = 0; j < k; ++j) {
				const Eigen::Vector3f d = points_[size_t(nn[i * k + j])] - mean;
				cov += d * d.transpose();
			}
			Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
			Eigen::Vector3f n = es.eigenvectors().col(0);
			normals_[i] = n.z() > 0 ? Eigen::Vector3f(-n) : n;
		}
	}
	useGrid_ = options.useGrid;
	cellM_ = options.gridCellM;
	if (!useGrid_)
		return 0;

	/* Grid over the bounding box plus margin; only cells within the margin of a point are filled. */
	Eigen::Vector3f lo = points_[0], hi = points_[0];
	for (const auto &p : points_) {
		lo = lo.cwiseMin(p);
		hi = hi.cwiseMax(p);
	}
	const float margin = options.gridMarginM;
	origin_ = lo - Eigen::Vector3f::Constant(margin);
	const Eigen::Vector3f extent = hi - lo + Eigen::Vector3f::Constant(2 * margin);
	nx_ = int(std::ceil(extent.x() / cellM_)) + 1;
	ny_ = int(std::ceil(extent.y() / cellM_)) + 1;
	nz_ = int(std::ceil(extent.z() / cellM_)) + 1;
	grid_.assign(size_t(nx_) * ny_ * nz_, -1);
	const int r = int(std::ceil(margin / cellM_));
	std::vector<int32_t> marked;
	for (const auto &p : points_) {
		const Eigen::Vector3f c = (p - origin_) / cellM_;
		const int cx = int(c.x()), cy = int(c.y()), cz = int(c.z());
		for (int z = std::max(0, cz - r); z <= std::min(nz_ - 1, cz + r); ++z)
			for (int y = std::max(0, cy - r); y <= std::min(ny_ - 1, cy + r); ++y)
				for (int x = std::max(0, cx - r); x <= std::min(nx_ - 1, cx + r); ++x) {
					int32_t &g = grid_[(size_t(z) * ny_ + y) * nx_ + x];
					if (g == -1) {
						g = -2;
						marked.push_back(int32_t((size_t(z) * ny_ + y) * nx_ + x));
					}
				}
	}
	std::vector<float> queries(marked.size() * 3);
	for (size_t i = 0; i < marked.size(); ++i) {
		const int32_t id = marked[i];
		const int x = id % nx_, y = (id / nx_) % ny_, z = id / (nx_ * ny_);
		queries[3 * i + 0] = origin_.x() + (x + 0.5f) * cellM_;
		queries[3 * i + 1] = origin_.y() + (y + 0.5f) * cellM_;
		queries[3 * i + 2] = origin_.z() + (z + 0.5f) * cellM_;
	}
	std::vector<int> indices(marked.size());
	std::vector<float> dists(marked.size());
	flann::Matrix<float> q(queries.data(), marked.size(), 3);
	flann::Matrix<int> ind(indices.data(), marked.size(), 1);
	flann::Matrix<float> dst(dists.data(), marked.size(), 1);
	flann_->index->knnSearch(q, ind, dst, 1, flann::SearchParams(-1));
	for (size_t i = 0; i < marked.size(); ++i)
		grid_[size_t(marked[i])] = indices[i];
	return 0;
}

int NearestReference::nearest(const Eigen::Vector3f &q) const noexcept
{
	if (points_.empty())
		return -1;
	if (useGrid_) {
		const Eigen::Vector3f c = (q - origin_) / cellM_;
		if (c.x() < 0 || c.y() < 0 || c.z() < 0)
			return -1;
		const int x = int(c.x()), y = int(c.y()), z = int(c.z());
		if (x >= nx_ || y >= ny_ || z >= nz_)
			return -1;
		const int32_t g = grid_[(size_t(z) * ny_ + y) * nx_ + x];
		return g >= 0 ? g : -1;
	}
	float query[3] = {q.x(), q.y(), q.z()};
	int index = -1;
	float dist = 0.0f;
	flann::Matrix<float> qm(query, 1, 3);
	flann::Matrix<int> im(&index, 1, 1);
	flann::Matrix<float> dm(&dist, 1, 1);
	flann_->index->knnSearch(qm, im, dm, 1, flann::SearchParams(-1));
	return index;
}

namespace {

/*
 * One correspondence pass: every data point (camera frame) mapped into the head frame by (hr, ht), its
 * nearest reference point within the rejection distance; fn(d, x, j, e2) per pair. \return pairs, sum e2
 */
template<typename Fn>
int forEachPair(std::span<const Eigen::Vector3f> data, const NearestReference &reference, const Eigen::Matrix3f &hr,
		const Eigen::Vector3f &ht, float reject2, double *sq, Fn &&fn)
{
	int n = 0;
	*sq = 0.0;
	for (const Eigen::Vector3f &d : data) {
		const Eigen::Vector3f x = hr * d + ht;
		const int j = reference.nearest(x);
		if (j < 0)
			continue;
		const float e2 = (reference.point(j) - x).squaredNorm();
		if (e2 > reject2)
			continue;
		fn(d, x, j);
		*sq += e2;
		++n;
	}
	return n;
}

/* The weight of a pair by its point-to-plane residual (IcpOptions::robustScaleM): Huber's, or Tukey's
 * biweight, which gives nothing beyond the scale. */
double robustWeight(float residualM, const IcpOptions &o) noexcept
{
	if (!(o.robustScaleM > 0.0f))
		return 1.0;
	const float a = std::fabs(residualM);
	if (o.robustTukey) {
		if (a >= o.robustScaleM)
			return 0.0;
		const float u = a / o.robustScaleM;
		return double((1.0f - u * u) * (1.0f - u * u));
	}
	return a <= o.robustScaleM ? 1.0 : double(o.robustScaleM / a);
}

/* Linearised point-to-plane: minimise sum(((I + [w]x) x_i + v - m_j) . n_j)^2 in the head frame. */
IcpResult alignPointToPlane(std::span<const Eigen::Vector3f> data, const NearestReference &reference,
			    int maxIterations, float reject2, const IcpOptions &options, FacePose *pose) noexcept
{
	IcpResult result;
	/* H: camera -> head, H = pose^-1 */
	Eigen::Matrix3f hr = pose->rotation.transpose();
	Eigen::Vector3f ht = -hr * pose->translationM;
	for (int it = 0; it < maxIterations; ++it) {
		Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
		Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
		double sq = 0.0;
		const int n = forEachPair(data, reference, hr, ht, reject2, &sq,
					  [&](const Eigen::Vector3f &, const Eigen::Vector3f &x, int j) {
						  const Eigen::Vector3f &m = reference.point(j);
						  const Eigen::Vector3f &nm = reference.normal(j);
						  Eigen::Matrix<double, 6, 1> J;
						  J.head<3>() = x.cross(nm).cast<double>();
						  J.tail<3>() = nm.cast<double>();
						  const float r = (m - x).dot(nm);
						  const double w = robustWeight(r, options);
						  A += w * J * J.transpose();
						  b += w * J * double(r);
					  });
		result.iterations = it + 1;
		result.inliers = n;
		if (n < 12)
			break;
		result.rmsM = float(std::sqrt(sq / n));
		const Eigen::Matrix<double, 6, 1> step = A.ldlt().solve(b);
		const Eigen::Vector3f w = step.head<3>().cast<float>(), v = step.tail<3>().cast<float>();
		if (!w.allFinite() || !v.allFinite())
			break;
		const float angle = w.norm();
		const Eigen::Matrix3f dR = angle > 0 ? Eigen::AngleAxisf(angle, w / angle).toRotationMatrix()
						     : Eigen::Matrix3f::Identity();
		hr = dR * hr;
		ht = dR * ht + v;
		if (angle < options.convergeRotationRad && v.norm() < options.convergeTranslationM) {
			result.converged = true;
			break;
		}
	}
	/* re-orthonormalise against float drift */
	const Eigen::Quaternionf q(hr);
	pose->rotation = q.normalized().toRotationMatrix().transpose();
	pose->translationM = -pose->rotation * ht;
	return result;
}

} /* namespace */

IcpResult alignIcp(std::span<const Eigen::Vector3f> data, const NearestReference &reference, int maxIterations,
		   float rejectDistanceM, const IcpOptions &options, FacePose *pose) noexcept
{
	IcpResult result;
	if (data.empty() || reference.empty())
		return result;
	const float reject2 = rejectDistanceM * rejectDistanceM;
	if (options.pointToPlane)
		return alignPointToPlane(data, reference, maxIterations, reject2, options, pose);
	for (int it = 0; it < maxIterations; ++it) {
		const Eigen::Matrix3f Rt = pose->rotation.transpose();
		/* Pairs (m in the head frame, d in the camera frame); accumulate means and covariance at once. */
		Eigen::Vector3d sm = Eigen::Vector3d::Zero(), sd = Eigen::Vector3d::Zero();
		Eigen::Matrix3d smd = Eigen::Matrix3d::Zero();
		double sq = 0.0;
		const int n = forEachPair(data, reference, Rt, -Rt * pose->translationM, reject2, &sq,
					  [&](const Eigen::Vector3f &d, const Eigen::Vector3f &, int j) {
						  const Eigen::Vector3d md = reference.point(j).cast<double>(), dd = d.cast<double>();
						  sm += md;
						  sd += dd;
						  smd += md * dd.transpose();
					  });
		result.iterations = it + 1;
		result.inliers = n;
		if (n < 6)
			break;
		result.rmsM = float(std::sqrt(sq / n));
		const Eigen::Vector3d mm = sm / n, md = sd / n;
		const Eigen::Matrix3d H = smd / n - mm * md.transpose();
		Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
		Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
		if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0)
			D(2, 2) = -1; /* reflection guard */
		const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
		const Eigen::Vector3d t = md - R * mm;
		const Eigen::Matrix3f Rf = R.cast<float>();
		const Eigen::Vector3f tf = t.cast<float>();
		const float dRot = Eigen::AngleAxisf(Rf * pose->rotation.transpose()).angle();
		const float dT = (tf - pose->translationM).norm();
		pose->rotation = Rf;
		pose->translationM = tf;
		if (dRot < options.convergeRotationRad && dT < options.convergeTranslationM) {
			result.converged = true;
			break;
		}
	}
	return result;
}

std::vector<Eigen::Vector3f> makeGenericHeadModel(float spacingM, float pitchCorrectionRad)
{
	/* Semi-axes and centre of the skull ellipsoid, chosen to match an adult head (ICT-FaceKit scale). */
	constexpr float ax = 0.078f, ay = 0.115f, az = 0.112f, cy = 0.015f;
	std::vector<Eigen::Vector3f> pts;
	for (float y = -0.095f; y <= 0.115f; y += spacingM) {
		for (float x = -0.075f; x <= 0.075f; x += spacingM) {
			const float e = 1.0f - (x * x) / (ax * ax) - ((y - cy) * (y - cy)) / (ay * ay);
			if (e <= 0.05f)
				continue;
			float z = -az * std::sqrt(e);
			/* nose: a ridge from the brows down to the tip at y ~ 0.004 */
			const float noseY = std::clamp((y - 0.004f) / 0.045f, 0.0f, 1.0f);
			if (y > -0.015f && y < 0.05f)
				z -= 0.022f * (1.0f - 0.6f * noseY) * std::exp(-(x * x) / (2 * 0.011f * 0.011f)) *
				     std::exp(-((y - 0.004f) * (y - 0.004f)) / (2 * 0.03f * 0.03f)) * (y > -0.015f);
			/* eye sockets and brow ridge */
			for (float ex : {-0.032f, 0.032f})
				z += 0.008f * std::exp(-((x - ex) * (x - ex) + (y - 0.032f) * (y - 0.032f)) / (2 * 0.012f * 0.012f));
			z -= 0.004f * std::exp(-((y - 0.05f) * (y - 0.05f)) / (2 * 0.008f * 0.008f));
			pts.emplace_back(x, y, z);
		}
	}
	/* The ellipsoid's profile is tilted against a real head: fitted to ICT-FaceKit renders (the expressions
	 * scenario, docs/pipeline.md) the bare model read a constant -13.7 degrees of pitch. */
	const Eigen::Matrix3f tilt = Eigen::AngleAxisf(pitchCorrectionRad, Eigen::Vector3f::UnitX()).toRotationMatrix();
	for (auto &p : pts)
		p = tilt * p;
	return pts;
}

} /* namespace facekiosk::pipeline */
