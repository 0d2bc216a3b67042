#include "pipeline/face/head_segmenter.h"

#include <algorithm>
#include <cerrno>
#include <cmath>

namespace facekiosk::pipeline {

namespace {
constexpr float kHistogramBinMm = 10.0f;
constexpr int kMaxClusters = 8;
} /* namespace */

int HeadSegmenter::configure(int width, int height)
{
	if (width <= 0 || height <= 0 || options_.gridStep < 1 || options_.clusters < 1 ||
	    options_.clusters > kMaxClusters)
		return -EINVAL;
	width_ = width;
	height_ = height;
	gridW_ = width / options_.gridStep;
	gridH_ = height / options_.gridStep;
	const size_t cells = size_t(gridW_) * gridH_;
	cellDepth_.assign(cells, 0);
	labels_.assign(cells, 0);
	queue_.assign(cells, 0);
	histogram_.assign(size_t(std::ceil(options_.maxDepthMm / kHistogramBinMm)) + 1, 0.0f);
	/* label 0 = none; at most one label per cell */
	count_.assign(cells + 1, 0);
	topRow_.assign(cells + 1, 0);
	headBottomRow_.assign(cells + 1, -1);
	topDepthSum_.assign(cells + 1, 0.0);
	topDepthCount_.assign(cells + 1, 0);
	candidates_.assign(cells / 8 + 1, HeadRegion{});
	return 0;
}

int HeadSegmenter::segment(const uint16_t *depthMm, const ColorIntrinsics &K, std::span<HeadRegion> out) noexcept
{
	if (!depthMm || gridW_ == 0)
		return 0;
	const int step = options_.gridStep;
	const size_t cells = size_t(gridW_) * gridH_;

	/* Sample the grid and build the depth histogram for K-means. */
	std::fill(histogram_.begin(), histogram_.end(), 0.0f);
	size_t valid = 0;
	for (int gy = 0; gy < gridH_; ++gy) {
		const uint16_t *row = depthMm + size_t(gy * step + step / 2) * width_;
		for (int gx = 0; gx < gridW_; ++gx) {
			uint16_t d = row[gx * step + step / 2];
			if (d < options_.minDepthMm || d >= options_.maxDepthMm)
				d = 0;
			cellDepth_[gy * gridW_ + gx] = d;
			if (d) {
				histogram_[size_t(d / kHistogramBinMm)] += 1.0f;
				++valid;
			}
		}
	}
	if (valid < size_t(options_.minCells))
		return 0;

	/* 1-D K-means on the histogram, initialised at the quantiles. */
	const int k = options_.clusters;
	float centre[kMaxClusters];
	{
		double acc = 0.0;
		int c = 0;
		for (size_t b = 0; b < histogram_.size() && c < k; ++b) {
			acc += histogram_[b];
			while (c < k && acc >= (c + 0.5) * double(valid) / k)
				centre[c++] = (b + 0.5f) * kHistogramBinMm;
		}
		for (; c < k; ++c)
			centre[c] = options_.maxDepthMm;
	}
	for (int it = 0; it < options_.kmeansIterations; ++it) {
		double sum[kMaxClusters] = {}, weight[kMaxClusters] = {};
		for (size_t b = 0; b < histogram_.size(); ++b) {
			if (histogram_[b] == 0.0f)
				continue;
			const float z = (b + 0.5f) * kHistogramBinMm;
			int best = 0;
			for (int c = 1; c < k; ++c)
				if (std::fabs(z - centre[c]) < std::fabs(z - centre[best]))
					best = c;
			sum[best] += double(z) * histogram_[b];
			weight[best] += histogram_[b];
		}
		for (int c = 0; c < k; ++c)
			if (weight[c] > 0)
				centre[c] = float(sum[c] / weight[c]);
	}
	for (int i = 1; i < k; ++i) /* insertion sort: k is tiny */
		for (int j = i; j > 0 && centre[j - 1] > centre[j]; --j)
			std::swap(centre[j - 1], centre[j]);
	/* The farthest cluster is background when it lies beyond where visitors stand. */
	foregroundLimitMm_ = options_.maxForegroundDepthMm;
	if (k >= 2 && centre[k - 1] > options_.maxForegroundDepthMm)
		foregroundLimitMm_ = std::min(foregroundLimitMm_, 0.5f * (centre[k - 2] + centre[k - 1]));

	/* Connected components over foreground cells, 4-connected with a depth-continuity rule. */
	std::fill(labels_.begin(), labels_.end(), 0);
	int nextLabel = 1;
	for (size_t seed = 0; seed < cells; ++seed) {
		const uint16_t ds = cellDepth_[seed];
		if (!ds || ds >= foregroundLimitMm_ || labels_[seed])
			continue;
		const int label = nextLabel++;
		size_t head = 0, tail = 0;
		queue_[tail++] = int32_t(seed);
		labels_[seed] = label;
		int count = 0, top = gridH_;
		while (head < tail) {
			const int32_t c = queue_[head++];
			const int cy = c / gridW_, cx = c % gridW_;
			const int dc = cellDepth_[c];
			++count;
			top = std::min(top, cy);
			const int nb[4] = {cx > 0 ? c - 1 : -1, cx + 1 < gridW_ ? c + 1 : -1, cy > 0 ? c - gridW_ : -1,
					   cy + 1 < gridH_ ? c + gridW_ : -1};
			for (int n : nb) {
				if (n < 0 || labels_[n])
					continue;
				const int dn = cellDepth_[n];
				if (!dn || dn >= foregroundLimitMm_ || std::abs(dn - dc) > options_.neighbourJumpMm)
					continue;
				labels_[n] = label;
				queue_[tail++] = n;
			}
		}
		count_[label] = count;
		topRow_[label] = top;
		topDepthSum_[label] = 0.0;
		topDepthCount_[label] = 0;
		headBottomRow_[label] = -1;
	}

	/* Depth of each component's top rows gives the head's pixel height. */
	for (size_t c = 0; c < cells; ++c) {
		const int l = labels_[c];
		if (l && count_[l] >= options_.minCells && int(c / gridW_) <= topRow_[l] + 2) {
			topDepthSum_[l] += cellDepth_[c];
			++topDepthCount_[l];
		}
	}
	int nCand = 0;
	for (int l = 1; l < nextLabel && nCand < int(candidates_.size()); ++l) {
		if (count_[l] < options_.minCells || !topDepthCount_[l])
			continue;
		const float z = float(topDepthSum_[l] / topDepthCount_[l]) * 0.001f;
		headBottomRow_[l] = topRow_[l] + int(options_.headHeightM * K.fy / z / step);
		HeadRegion &r = candidates_[nCand++];
		r = HeadRegion{};
		r.label = l;
		r.box = {width_, height_, 0, 0};
	}
	/* Accumulate the head cells of each candidate. */
	for (int gy = 0; gy < gridH_; ++gy) {
		for (int gx = 0; gx < gridW_; ++gx) {
			const int l = labels_[gy * gridW_ + gx];
			if (!l || gy > headBottomRow_[l])
				continue;
			/* candidates are in label order: find by a short scan (few candidates) */
			for (int i = 0; i < nCand; ++i) {
				HeadRegion &r = candidates_[i];
				if (r.label != l)
					continue;
				const float zM = cellDepth_[gy * gridW_ + gx] * 0.001f;
				const int u = gx * step + step / 2, v = gy * step + step / 2;
				r.centroidM += Eigen::Vector3f((u - K.cx) * zM / K.fx, -(v - K.cy) * zM / K.fy, zM);
				r.depthMm += zM * 1000.0f;
				++r.cells;
				r.box.x0 = std::min(r.box.x0, gx * step);
				r.box.y0 = std::min(r.box.y0, gy * step);
				r.box.x1 = std::max(r.box.x1, (gx + 1) * step);
				r.box.y1 = std::max(r.box.y1, (gy + 1) * step);
				break;
			}
		}
	}
	int n = 0;
	for (int i = 0; i < nCand; ++i) {
		HeadRegion &r = candidates_[i];
		if (r.cells < options_.minCells)
			continue;
		r.centroidM /= float(r.cells);
		r.depthMm /= float(r.cells);
		const float zM = r.depthMm * 0.001f;
		const float wM = r.box.width() * zM / K.fx, hM = r.box.height() * zM / K.fy;
		if (wM < options_.minHeadWidthM || wM > options_.maxHeadWidthM || hM < options_.minHeadHeightM)
			continue;
		candidates_[n++] = r;
	}
	std::sort(candidates_.begin(), candidates_.begin() + n,
		  [](const HeadRegion &a, const HeadRegion &b) { return a.cells > b.cells; });
	const int written = std::min(n, int(out.size()));
	std::copy(candidates_.begin(), candidates_.begin() + written, out.begin());
	return written;
}

} /* namespace facekiosk::pipeline */
