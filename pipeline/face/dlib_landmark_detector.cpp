/*
 * dlib's HOG face detector and dlib's 68-point model behind LandmarkDetector.
 *
 * The model's regression trees are evaluated by our own code (ErtModel below), not by
 * dlib::shape_predictor, which allocates its shape, feature and result vectors on every call. The model
 * file is read with dlib's deserialisers into its public parts; the evaluation follows the published
 * algorithm (Kazemi and Sullivan 2014, "One millisecond face alignment with an ensemble of regression
 * trees"): for each cascade level, the level's feature pixels are placed relative to their anchor
 * landmarks through the similarity transform that maps the mean shape to the current shape, sampled, and
 * every tree of the level adds the leaf its pixel-difference tests lead to. Everything is preallocated
 * at load time, so fit() allocates nothing.
 */
#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <vector>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>

#include "pipeline/face/landmark_detector.h"
#include "pipeline/log.h"

namespace facekiosk::pipeline {

namespace {

namespace fs = std::filesystem;

/* Find the model: the path itself, or its .bz2 decompressed once into the cache. */
std::optional<fs::path> resolveModel(const fs::path &path)
{
	std::error_code ec;
	if (fs::is_regular_file(path, ec))
		return path;
	fs::path packed = path;
	if (path.extension() != ".bz2")
		packed += ".bz2";
	if (!fs::is_regular_file(packed, ec))
		return std::nullopt;
	const char *xdg = std::getenv("XDG_CACHE_HOME");
	const char *home = std::getenv("HOME");
	fs::path cache = xdg && *xdg ? fs::path(xdg) : fs::path(home ? home : "/tmp") / ".cache";
	cache /= "facekiosk";
	fs::create_directories(cache, ec);
	fs::path out = cache / packed.stem();
	if (fs::is_regular_file(out, ec))
		return out;
	/* bzip2 is a dependency of libdlib-data's compressed form only; the Debian package ships it plain. */
	const fs::path tmp = out.string() + ".part";
	const std::string cmd = "bzip2 -dc '" + packed.string() + "' > '" + tmp.string() + "'";
	if (std::system(cmd.c_str()) != 0)
		return std::nullopt;
	fs::rename(tmp, out, ec);
	if (ec)
		return std::nullopt;
	return out;
}

/*
 * An ensemble-of-regression-trees shape model in flat, preallocated arrays. Shapes live in the face
 * box's normalised frame: (0, 0) is the box's top-left corner, (1, 1) its bottom-right one.
 */
class ErtModel
{
public:
	struct Split {
		uint16_t a, b; /* feature pixel indices: go left when value[a] - value[b] > thresh */
		float thresh;
	};

	/* Read dlib's serialised shape_predictor (version 1) into the flat arrays. */
	int load(const fs::path &path)
	{
		std::ifstream in(path, std::ios::binary);
		if (!in) {
			log().error("cannot open landmark model {}", path.string());
			return -ENOENT;
		}
		int version = 0;
		dlib::matrix<float, 0, 1> initial;
		std::vector<std::vector<dlib::impl::regression_tree>> forests;
		std::vector<std::vector<unsigned long>> anchors;
		std::vector<std::vector<dlib::vector<float, 2>>> deltas;
		try {
			dlib::deserialize(version, in);
			if (version != 1) {
				log().error("landmark model {}: unknown version {}", path.string(), version);
				return -EINVAL;
			}
			dlib::deserialize(initial, in);
			dlib::deserialize(forests, in);
			dlib::deserialize(anchors, in);
			dlib::deserialize(deltas, in);
		} catch (const std::exception &e) {
			log().error("cannot read landmark model {}: {}", path.string(), e.what());
			return -EINVAL;
		}
		points_ = int(initial.size() / 2);
		if (points_ != kLandmarkCount || forests.empty() || anchors.size() != forests.size() ||
		    deltas.size() != forests.size()) {
			log().error("landmark model {}: {} points, {} levels: not a 68-point model", path.string(), points_,
				    forests.size());
			return -EINVAL;
		}
		initial_.assign(initial.begin(), initial.end());
		levels_.clear();
		size_t splitCount = 0, leafCount = 0, pixelCount = 0;
		for (size_t l = 0; l < forests.size(); ++l) {
			Level lv;
			lv.trees = int(forests[l].size());
			lv.splitsPerTree = lv.trees ? int(forests[l][0].splits.size()) : 0;
			lv.pixels = int(anchors[l].size());
			if (lv.trees == 0 || lv.pixels == 0 || lv.pixels > 65535 || deltas[l].size() != anchors[l].size()) {
				log().error("landmark model {}: malformed level {}", path.string(), l);
				return -EINVAL;
			}
			lv.splitOffset = splitCount;
			lv.leafOffset = leafCount;
			lv.pixelOffset = pixelCount;
			splitCount += size_t(lv.trees) * size_t(lv.splitsPerTree);
			leafCount += size_t(lv.trees) * size_t(lv.splitsPerTree + 1) * size_t(2 * points_);
			pixelCount += size_t(lv.pixels);
			levels_.push_back(lv);
		}
		splits_.resize(splitCount);
		leaves_.resize(leafCount);
		anchor_.resize(pixelCount);
		delta_.resize(2 * pixelCount);
		size_t maxPixels = 0;
		for (size_t l = 0; l < forests.size(); ++l) {
			const Level &lv = levels_[l];
			maxPixels = std::max(maxPixels, size_t(lv.pixels));
			for (int p = 0; p < lv.pixels; ++p) {
				if (anchors[l][size_t(p)] >= size_t(points_))
					return badModel(path, l);
				anchor_[lv.pixelOffset + size_t(p)] = uint16_t(anchors[l][size_t(p)]);
				delta_[2 * (lv.pixelOffset + size_t(p))] = deltas[l][size_t(p)].x();
				delta_[2 * (lv.pixelOffset + size_t(p)) + 1] = deltas[l][size_t(p)].y();
			}
			for (int t = 0; t < lv.trees; ++t) {
				const auto &tree = forests[l][size_t(t)];
				/* Complete trees only: the leaf index is then the node index minus the split count. */
				if (int(tree.splits.size()) != lv.splitsPerTree || int(tree.leaf_values.size()) != lv.splitsPerTree + 1)
					return badModel(path, l);
				for (int s = 0; s < lv.splitsPerTree; ++s) {
					const auto &sp = tree.splits[size_t(s)];
					if (sp.idx1 >= size_t(lv.pixels) || sp.idx2 >= size_t(lv.pixels))
						return badModel(path, l);
					splits_[lv.splitOffset + size_t(t) * size_t(lv.splitsPerTree) + size_t(s)] =
						Split{uint16_t(sp.idx1), uint16_t(sp.idx2), sp.thresh};
				}
				for (int k = 0; k <= lv.splitsPerTree; ++k) {
					const auto &leaf = tree.leaf_values[size_t(k)];
					if (leaf.size() != 2 * points_)
						return badModel(path, l);
					float *dst = &leaves_[lv.leafOffset + (size_t(t) * size_t(lv.splitsPerTree + 1) + size_t(k)) *
										      size_t(2 * points_)];
					std::copy(leaf.begin(), leaf.end(), dst);
				}
			}
		}
		values_.assign(maxPixels, 0.0f);
		shape_.assign(size_t(2 * points_), 0.0f);
		/* The mean shape centred, for the per-level similarity fit. */
		float mx = 0, my = 0;
		for (int i = 0; i < points_; ++i)
			mx += initial_[size_t(2 * i)], my += initial_[size_t(2 * i + 1)];
		initialMean_ = {mx / float(points_), my / float(points_)};
		initialNorm_ = 0.0;
		for (int i = 0; i < points_; ++i) {
			const double dx = initial_[size_t(2 * i)] - initialMean_[0], dy = initial_[size_t(2 * i + 1)] - initialMean_[1];
			initialNorm_ += dx * dx + dy * dy;
		}
		return 0;
	}

	int levels() const { return int(levels_.size()); }

	/*
	 * The box a shape implies: the least-squares similarity that maps the mean shape (box-normalised) onto
	 * it. This is the relation between the model's training boxes and shapes, so it places the box the way
	 * the model expects at any scale and roll. Returns origin and A as fit() takes them.
	 */
	void boxFromShape(const LandmarkPoints &pts, Eigen::Vector2f *origin, Eigen::Matrix2f *A) const noexcept
	{
		double cx = 0, cy = 0;
		for (const auto &p : pts)
			cx += p.x(), cy += p.y();
		cx /= points_, cy /= points_;
		double sa = 0, sb = 0;
		for (int i = 0; i < points_; ++i) {
			const double fx = initial_[size_t(2 * i)] - initialMean_[0], fy = initial_[size_t(2 * i + 1)] - initialMean_[1];
			const double tx = pts[size_t(i)].x() - cx, ty = pts[size_t(i)].y() - cy;
			sa += fx * tx + fy * ty;
			sb += fx * ty - fy * tx;
		}
		const float a = float(sa / initialNorm_), b = float(sb / initialNorm_);
		*A << a, -b, b, a;
		*origin = Eigen::Vector2f(float(cx), float(cy)) - *A * Eigen::Vector2f(initialMean_[0], initialMean_[1]);
	}
	size_t leafBytes() const { return leaves_.size() * sizeof(float); }

	/*
	 * Fit the shape in a box given as an affine map from the normalised frame to the image:
	 * image = origin + A * (u, v). Writes image coordinates (sub-pixel). Allocates nothing.
	 */
	void fit(const GrayView &img, const Eigen::Vector2f &origin, const Eigen::Matrix2f &A, LandmarkPoints *out) noexcept
	{
		std::copy(initial_.begin(), initial_.end(), shape_.begin());
		const int n2 = 2 * points_;
		for (const Level &lv : levels_) {
			/* Similarity from the mean shape to the current one (least squares, closed form in 2-D). */
			double cx = 0, cy = 0;
			for (int i = 0; i < points_; ++i)
				cx += shape_[size_t(2 * i)], cy += shape_[size_t(2 * i + 1)];
			cx /= points_, cy /= points_;
			double sa = 0, sb = 0;
			for (int i = 0; i < points_; ++i) {
				const double fx = initial_[size_t(2 * i)] - initialMean_[0], fy = initial_[size_t(2 * i + 1)] - initialMean_[1];
				const double tx = shape_[size_t(2 * i)] - cx, ty = shape_[size_t(2 * i + 1)] - cy;
				sa += fx * tx + fy * ty;
				sb += fx * ty - fy * tx;
			}
			const float a = float(sa / initialNorm_), b = float(sb / initialNorm_);
			const uint16_t *anchor = &anchor_[lv.pixelOffset];
			const float *delta = &delta_[2 * lv.pixelOffset];
			for (int p = 0; p < lv.pixels; ++p) {
				const float dx = delta[2 * p], dy = delta[2 * p + 1];
				const float u = a * dx - b * dy + shape_[size_t(2 * anchor[p])];
				const float v = b * dx + a * dy + shape_[size_t(2 * anchor[p] + 1)];
				const float x = origin.x() + A(0, 0) * u + A(0, 1) * v;
				const float y = origin.y() + A(1, 0) * u + A(1, 1) * v;
				const long px = long(std::floor(x + 0.5f)), py = long(std::floor(y + 0.5f));
				values_[size_t(p)] = px >= 0 && py >= 0 && px < img.width && py < img.height
							     ? float(img.data[size_t(py) * size_t(img.stride) + size_t(px)])
							     : 0.0f;
			}
			const Split *split = &splits_[lv.splitOffset];
			const float *leaf = &leaves_[lv.leafOffset];
			const int ns = lv.splitsPerTree;
			const size_t leafStride = size_t(n2), treeLeaves = size_t(ns + 1) * leafStride;
			float *shape = shape_.data();
			for (int t = 0; t < lv.trees; ++t, split += ns, leaf += treeLeaves) {
				int node = 0;
				while (node < ns) {
					const Split &s = split[node];
					node = values_[s.a] - values_[s.b] > s.thresh ? 2 * node + 1 : 2 * node + 2;
				}
				const float *value = leaf + size_t(node - ns) * leafStride;
				if (n2 == 2 * kLandmarkCount) /* a fixed length, so the compiler vectorises the sum */
					addFixed<2 * kLandmarkCount>(shape, value);
				else
					for (int k = 0; k < n2; ++k)
						shape[k] += value[k];
			}
		}
		for (int i = 0; i < points_; ++i) {
			const float u = shape_[size_t(2 * i)], v = shape_[size_t(2 * i + 1)];
			(*out)[size_t(i)] = origin + A * Eigen::Vector2f(u, v);
		}
	}

private:
	template <int N> static void addFixed(float *__restrict dst, const float *__restrict src) noexcept
	{
		for (int k = 0; k < N; ++k)
			dst[k] += src[k];
	}

	struct Level {
		int trees = 0, splitsPerTree = 0, pixels = 0;
		size_t splitOffset = 0, leafOffset = 0, pixelOffset = 0;
	};

	int badModel(const fs::path &path, size_t level)
	{
		log().error("landmark model {}: malformed level {}", path.string(), level);
		return -EINVAL;
	}

	int points_ = 0;
	std::vector<float> initial_;
	std::array<float, 2> initialMean_{};
	double initialNorm_ = 1.0;
	std::vector<Level> levels_;
	std::vector<Split> splits_;
	std::vector<float> leaves_;
	std::vector<uint16_t> anchor_;
	std::vector<float> delta_;
	/* per-call scratch */
	std::vector<float> values_;
	std::vector<float> shape_;
};

class DlibLandmarkDetector final : public LandmarkDetector
{
public:
	std::string_view name() const override { return "dlib-68"; }

	bool load(const fs::path &model)
	{
		try {
			detector_ = dlib::get_frontal_face_detector();
		} catch (const std::exception &e) {
			log().error("cannot create dlib's face detector: {}", e.what());
			return false;
		}
		if (ert_.load(model) < 0)
			return false;
		scaled_.create(960, 1280, CV_8UC1);
		return true;
	}

	int detectFaces(const GrayView &image, const PixelRect &roiIn, float expectedFaceWidthPx,
			std::span<PixelRect> out) noexcept override
	{
		PixelRect roi = roiIn;
		roi.x0 = std::max(0, roi.x0);
		roi.y0 = std::max(0, roi.y0);
		roi.x1 = std::min(image.width, roi.x1);
		roi.y1 = std::min(image.height, roi.y1);
		if (roi.width() < 32 || roi.height() < 32 || out.empty())
			return 0;
		const cv::Mat full(image.height, image.width, CV_8UC1, const_cast<uint8_t *>(image.data), image.stride);
		const cv::Mat src = full(cv::Rect(roi.x0, roi.y0, roi.width(), roi.height()));
		/* HOG finds faces of about 80 px and more: upscale small ones, never beyond the buffer. */
		float scale = expectedFaceWidthPx > 0 ? std::clamp(110.0f / expectedFaceWidthPx, 1.0f, 3.0f) : 1.0f;
		scale = std::min({scale, float(scaled_.cols) / roi.width(), float(scaled_.rows) / roi.height()});
		cv::Mat img = src;
		if (scale > 1.01f) {
			cv::Mat dst = scaled_(cv::Rect(0, 0, int(roi.width() * scale), int(roi.height() * scale)));
			cv::resize(src, dst, dst.size(), 0, 0, cv::INTER_LINEAR);
			img = dst;
		} else {
			scale = 1.0f;
		}
		std::vector<dlib::rectangle> faces;
		try {
			dlib::cv_image<unsigned char> dimg(img);
			faces = detector_(dimg);
		} catch (const std::exception &) {
			return 0;
		}
		int n = 0;
		for (const auto &f : faces) {
			if (n >= int(out.size()))
				break;
			out[n++] = PixelRect{roi.x0 + int(f.left() / scale), roi.y0 + int(f.top() / scale),
					     roi.x0 + int((f.right() + 1) / scale), roi.y0 + int((f.bottom() + 1) / scale)};
		}
		return n;
	}

	bool fit(const GrayView &image, const PixelRect &face, LandmarkPoints *points) noexcept override
	{
		if (face.empty() || !image.data)
			return false;
		/* The box convention of dlib's training: corners (x0, y0) and (x1 - 1, y1 - 1), inclusive. */
		const Eigen::Vector2f origin(float(face.x0), float(face.y0));
		const Eigen::Matrix2f A = Eigen::Vector2f(float(face.width() - 1), float(face.height() - 1)).asDiagonal();
		ert_.fit(image, origin, A, points);
		return true;
	}

	bool fitRotated(const GrayView &image, const RotatedBox &box, LandmarkPoints *points) noexcept override
	{
		if (!(box.size.x() > 1.0f && box.size.y() > 1.0f) || !image.data)
			return false;
		const float c = std::cos(box.rollRad), s = std::sin(box.rollRad);
		Eigen::Matrix2f R;
		R << c, -s, s, c;
		const Eigen::Matrix2f A = R * Eigen::Vector2f(box.size.x() - 1.0f, box.size.y() - 1.0f).asDiagonal();
		const Eigen::Vector2f origin = box.centre - A * Eigen::Vector2f(0.5f, 0.5f);
		ert_.fit(image, origin, A, points);
		return true;
	}

	bool refit(const GrayView &image, LandmarkPoints *points) noexcept override
	{
		if (!image.data)
			return false;
		Eigen::Vector2f origin;
		Eigen::Matrix2f A;
		ert_.boxFromShape(*points, &origin, &A);
		if (!(std::fabs(A.determinant()) > 16.0f))
			return false; /* a degenerate shape: under 4 px */
		ert_.fit(image, origin, A, points);
		return true;
	}

private:
	dlib::frontal_face_detector detector_;
	ErtModel ert_;
	cv::Mat scaled_;
};

} /* namespace */

std::unique_ptr<LandmarkDetector> createDlibLandmarkDetector(const std::string &modelPath)
{
	const auto model = resolveModel(modelPath);
	if (!model) {
		log().error("landmark model {} (or {}.bz2) not found: install libdlib-data", modelPath, modelPath);
		return nullptr;
	}
	auto detector = std::make_unique<DlibLandmarkDetector>();
	if (!detector->load(*model))
		return nullptr;
	return detector;
}

} /* namespace facekiosk::pipeline */
