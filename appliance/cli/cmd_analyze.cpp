/*
 * facekiosk analyze: run the vision pipeline (pipeline/face) over a fakenect recording or a video file and
 * write one CSV row per frame and tracked person (docs/pipeline.md). It never reads truth.csv.
 */
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "appliance/cli/commands.h"
#include "driver/recording/fakenect.h"
#include "driver/registration.h"
#include "pipeline/face/face_pipeline.h"

namespace facekiosk::appliance::cli {

namespace {

namespace pl = facekiosk::pipeline;

constexpr float kRadToDeg = 180.0f / std::numbers::pi_v<float>;

struct Timings {
	std::vector<double> total;
	std::array<std::vector<double>, pl::kFaceStageCount> stages;
};

/* Selected person's jawOpen, smile and blink per frame, for --plot. */
struct Trace {
	std::vector<float> jaw, smile, blink;
};

void writeHeader(std::FILE *out)
{
	std::fprintf(out, "frame,timestamp_us,person,selected,tx,ty,tz,yaw,pitch,roll,degraded");
	for (auto name : pl::kBlendshapeNames)
		std::fprintf(out, ",%.*s", int(name.size()), name.data());
	std::fprintf(out, "\n");
}

void writeRows(std::FILE *out, int64_t frame, const pl::FaceResult &r, Trace *trace)
{
	bool traced = false;
	for (int i = 0; i < r.personCount; ++i) {
		const pl::PersonResult &p = r.people[size_t(i)];
		const Eigen::Vector3f &t = p.pose.translationM;
		std::fprintf(out, "%lld,%lld,%d,%d,%.5f,%.5f,%.5f,%.3f,%.3f,%.3f,%d", (long long)frame,
			     (long long)r.timestampUs, p.id, p.selected ? 1 : 0, t.x(), t.y(), t.z(),
			     p.pose.yawRad() * kRadToDeg, p.pose.pitchRad() * kRadToDeg, p.pose.rollRad() * kRadToDeg,
			     p.degraded ? 1 : 0);
		for (float w : p.weights)
			std::fprintf(out, ",%.4f", w);
		std::fprintf(out, "\n");
		if (p.selected && trace) {
			auto w = [&](const char *n) { return p.weights[*pl::blendshapeIndex(n)]; };
			trace->jaw.push_back(w("jawOpen"));
			trace->smile.push_back(0.5f * (w("mouthSmile_L") + w("mouthSmile_R")));
			trace->blink.push_back(0.5f * (w("eyeBlink_L") + w("eyeBlink_R")));
			traced = true;
		}
	}
	if (trace && !traced) {
		trace->jaw.push_back(NAN);
		trace->smile.push_back(NAN);
		trace->blink.push_back(NAN);
	}
}

/* --measurements: the raw geometric measurements of every person and frame (before ranges), for diagnosis. */
void writeMeasurementHeader(std::FILE *out)
{
	std::fprintf(out, "frame,person,face_found");
	for (auto name : pl::kMeasurementNames)
		std::fprintf(out, ",%.*s", int(name.size()), name.data());
	for (int i = 0; i < pl::kLandmarkCount; ++i)
		std::fprintf(out, ",x%d,y%d", i, i);
	std::fprintf(out, "\n");
}

/* The measurements, then the frontalised landmarks (head frame x, y in mm). */
void writeMeasurementRows(std::FILE *out, int64_t frame, const pl::FaceResult &r, const pl::FacePipeline &pipeline)
{
	for (int i = 0; i < r.personCount; ++i) {
		const pl::PersonResult &p = r.people[size_t(i)];
		const pl::Measurements *m = pipeline.measurements(p.id);
		const pl::Landmarks *lm = pipeline.landmarks(p.id);
		if (!m || !lm)
			continue;
		std::fprintf(out, "%lld,%d,%d", (long long)frame, p.id, p.faceFound ? 1 : 0);
		for (float v : *m)
			std::fprintf(out, ",%.5f", v);
		for (const auto &q : lm->headM)
			std::fprintf(out, ",%.2f,%.2f", q.x() * 1000.0f, q.y() * 1000.0f);
		std::fprintf(out, "\n");
	}
}

void record(Timings *t, const pl::FaceResult &r)
{
	t->total.push_back(r.totalMs);
	for (size_t i = 0; i < pl::kFaceStageCount; ++i)
		t->stages[i].push_back(r.stages[i].ms);
}

/* One frame through the pipeline, then its rows: the same for recordings and videos. */
void analyzeFrame(pl::FacePipeline &pipeline, const pl::FaceFrame &f, int64_t frame, std::FILE *out,
		  Timings *timings, Trace *trace, std::FILE *meas)
{
	const pl::FaceResult &r = pipeline.process(f);
	record(timings, r);
	writeRows(out, frame, r, trace);
	if (meas)
		writeMeasurementRows(meas, frame, r, pipeline);
}

double percentile(std::vector<double> v, double q)
{
	if (v.empty())
		return 0.0;
	std::sort(v.begin(), v.end());
	const size_t i = std::min(v.size() - 1, size_t(std::ceil(q * double(v.size()))) - (q > 0 ? 1 : 0));
	return v[i];
}

int writeStats(const std::string &path, const Timings &t)
{
	std::FILE *f = std::fopen(path.c_str(), "w");
	if (!f) {
		std::fprintf(stderr, "facekiosk analyze: cannot write %s\n", path.c_str());
		return 1;
	}
	std::fprintf(f, "{\"total\": {\"median_ms\": %.4f, \"p99_ms\": %.4f}, \"stages\": {", percentile(t.total, 0.5),
		     percentile(t.total, 0.99));
	for (size_t i = 0; i < pl::kFaceStageCount; ++i)
		std::fprintf(f, "%s\"%.*s\": {\"median_ms\": %.4f, \"p99_ms\": %.4f}", i ? ", " : "",
			     int(pl::kFaceStageNames[i].size()), pl::kFaceStageNames[i].data(), percentile(t.stages[i], 0.5),
			     percentile(t.stages[i], 0.99));
	std::fprintf(f, "}, \"frames\": %zu}\n", t.total.size());
	std::fclose(f);
	return 0;
}

/* jawOpen, smile and blink of the selected person over time, drawn with OpenCV. */
int writePlot(const std::string &path, const Trace &tr, double fps, const std::string &title)
{
	const int w = 1000, h = 420, left = 60, right = 20, top = 40, bottom = 50;
	cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
	const int n = int(tr.jaw.size());
	auto X = [&](int i) { return left + int(double(i) / std::max(1, n - 1) * (w - left - right)); };
	auto Y = [&](float v) { return top + int((1.0f - v) * float(h - top - bottom)); };
	for (int k = 0; k <= 4; ++k) {
		const float v = float(k) / 4.0f;
		cv::line(img, {left, Y(v)}, {w - right, Y(v)}, cv::Scalar(225, 225, 225));
		cv::putText(img, cv::format("%.2f", v), {8, Y(v) + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
	}
	const double seconds = n / std::max(1.0, fps);
	for (int s = 0; s <= int(seconds); s += std::max(1, int(seconds / 10))) {
		const int x = X(int(s * fps));
		cv::line(img, {x, h - bottom}, {x, h - bottom + 5}, cv::Scalar(0, 0, 0));
		cv::putText(img, cv::format("%ds", s), {x - 8, h - bottom + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0));
	}
	cv::rectangle(img, {left, top}, {w - right, h - bottom}, cv::Scalar(0, 0, 0));
	const struct {
		const std::vector<float> *v;
		cv::Scalar colour;
		const char *name;
	} series[] = {{&tr.jaw, cv::Scalar(200, 60, 0), "jawOpen"},
		      {&tr.smile, cv::Scalar(0, 160, 0), "mouthSmile (L+R)/2"},
		      {&tr.blink, cv::Scalar(0, 0, 210), "eyeBlink (L+R)/2"}};
	int legendX = left + 10;
	for (const auto &s : series) {
		for (int i = 1; i < n; ++i) {
			const float a = (*s.v)[size_t(i - 1)], b = (*s.v)[size_t(i)];
			if (std::isfinite(a) && std::isfinite(b))
				cv::line(img, {X(i - 1), Y(a)}, {X(i), Y(b)}, s.colour, 2, cv::LINE_AA);
		}
		cv::line(img, {legendX, 22}, {legendX + 25, 22}, s.colour, 3);
		cv::putText(img, s.name, {legendX + 30, 27}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0));
		legendX += 230;
	}
	cv::putText(img, title, {left, h - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(60, 60, 60));
	if (!cv::imwrite(path, img)) {
		std::fprintf(stderr, "facekiosk analyze: cannot write %s\n", path.c_str());
		return 1;
	}
	return 0;
}

struct Ablation {
	std::string estimator; /* empty: the pipeline's default (median-trimmed) */
	bool noWeighting = false, noCompensation = false, noMerging = false;
};

void applyAblation(const Ablation &a, pl::FacePipelineOptions *o)
{
	o->expression.samples.weighting = !a.noWeighting;
	o->expression.samples.compensation = !a.noCompensation;
	o->expression.samples.merging = !a.noMerging;
	if (a.estimator.empty())
		return;
	o->expression.estimator = a.estimator == "minmax"	 ? pl::RangeEstimator::RunningMinMax
				  : a.estimator == "median"	 ? pl::RangeEstimator::MedianDecay
				  : a.estimator == "median-trimmed" ? pl::RangeEstimator::MedianTrimmed
								 : pl::RangeEstimator::Paper;
}

/* Pair every depth frame with the colour frame nearest in device time (60 MHz ticks). */
std::vector<int> pairColour(const std::vector<driver::RecordingEntry> &entries)
{
	std::vector<int> rgb;
	for (size_t i = 0; i < entries.size(); ++i)
		if (entries[i].type == driver::SampleType::Rgb)
			rgb.push_back(int(i));
	std::vector<int> pair;
	size_t j = 0;
	for (const auto &e : entries) {
		if (e.type != driver::SampleType::Depth)
			continue;
		if (rgb.empty()) {
			pair.push_back(-1);
			continue;
		}
		auto dist = [&](size_t k) {
			return std::abs(int64_t(int32_t(entries[size_t(rgb[k])].timestamp60MHz - e.timestamp60MHz)));
		};
		while (j + 1 < rgb.size() && dist(j + 1) <= dist(j))
			++j;
		pair.push_back(rgb[j]);
	}
	return pair;
}

int analyzeRecording(const std::string &dir, pl::FacePipelineOptions options, std::FILE *out, Timings *timings,
		     Trace *trace, std::FILE *meas, int maxFrames)
{
	auto reader = driver::FakenectReader::open(dir);
	if (!reader) {
		std::fprintf(stderr, "facekiosk analyze: cannot open recording %s\n", dir.c_str());
		return 1;
	}
	/* A device.json with reg_info means raw depth from a real Kinect: register it to the colour camera.
	 * Synthetic recordings are rendered from the colour camera and carry no reg_info. */
	driver::Calibration calibration = driver::defaultCalibration();
	bool registerDepth = false;
	if (auto json = reader->deviceJson()) {
		if (auto c = driver::parseDeviceJson(*json)) {
			calibration = *c;
			registerDepth = json->find("reg_info") != std::string::npos;
		}
	}
	auto registration = driver::Registration::create(calibration);
	if (!registration)
		return 1;
	auto pipeline = pl::FacePipeline::create(options);
	if (!pipeline)
		return 1;
	const auto &entries = reader->entries();
	const std::vector<int> colour = pairColour(entries);
	std::vector<uint16_t> raw(640 * 480), mm(640 * 480);
	std::vector<uint8_t> rgb(640 * 480 * 3, 0);
	int64_t frame = 0;
	int lastRgb = -1;
	int64_t elapsedTicks = 0;
	uint32_t prevTs = 0;
	for (const auto &e : entries) {
		if (e.type != driver::SampleType::Depth)
			continue;
		if (maxFrames >= 0 && frame >= maxFrames)
			break;
		const int c = colour[size_t(frame)];
		if (c >= 0 && c != lastRgb) {
			if (reader->readRgb(entries[size_t(c)], rgb) < 0) {
				std::fprintf(stderr, "facekiosk analyze: bad colour frame %s\n", entries[size_t(c)].fileName.c_str());
				return 1;
			}
			lastRgb = c;
		}
		if (reader->readDepth(e, raw) < 0) {
			std::fprintf(stderr, "facekiosk analyze: bad depth frame %s\n", e.fileName.c_str());
			return 1;
		}
		const int rc = registerDepth ? registration->registerDepth(raw, mm) : registration->depthToMm(raw, mm);
		if (rc < 0)
			return 1;
		if (frame == 0)
			prevTs = e.timestamp60MHz;
		elapsedTicks += int64_t(uint32_t(e.timestamp60MHz - prevTs)); /* wraps every 71 s */
		prevTs = e.timestamp60MHz;
		pl::FaceFrame f;
		f.rgb = rgb.data();
		f.depthMm = mm.data();
		f.timestampUs = elapsedTicks / 60;
		analyzeFrame(*pipeline, f, frame++, out, timings, trace, meas);
	}
	return 0;
}

int analyzeVideo(const std::string &path, pl::FacePipelineOptions options, std::FILE *out, Timings *timings,
		 Trace *trace, std::FILE *meas, int maxFrames, double *fps)
{
	cv::VideoCapture cap(path);
	if (!cap.isOpened()) {
		std::fprintf(stderr, "facekiosk analyze: cannot open video %s\n", path.c_str());
		return 1;
	}
	const int w = int(cap.get(cv::CAP_PROP_FRAME_WIDTH)), h = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
	*fps = cap.get(cv::CAP_PROP_FPS);
	if (!(*fps > 0))
		*fps = 30.0;
	options.width = w;
	options.height = h;
	options.rgbOnly = true;
	/* An unknown webcam: the Kinect colour camera's field of view, scaled to the frame width. */
	options.intrinsics.fx = options.intrinsics.fy = 525.0f * float(w) / 640.0f;
	options.intrinsics.cx = 0.5f * float(w) - 0.5f;
	options.intrinsics.cy = 0.5f * float(h) - 0.5f;
	auto pipeline = pl::FacePipeline::create(options);
	if (!pipeline)
		return 1;
	cv::Mat bgr, rgb(h, w, CV_8UC3);
	int64_t frame = 0;
	while (cap.read(bgr)) {
		if (maxFrames >= 0 && frame >= maxFrames)
			break;
		if (bgr.cols != w || bgr.rows != h)
			cv::resize(bgr, bgr, cv::Size(w, h));
		cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
		pl::FaceFrame f;
		f.rgb = rgb.data;
		f.width = w;
		f.height = h;
		f.timestampUs = int64_t(double(frame) * 1e6 / *fps);
		analyzeFrame(*pipeline, f, frame++, out, timings, trace, meas);
	}
	if (frame == 0) {
		std::fprintf(stderr, "facekiosk analyze: no frame decoded from %s\n", path.c_str());
		return 1;
	}
	return 0;
}

} /* namespace */

int analyze(int argc, char **argv)
{
	CLI::App app{"Run the vision pipeline over a fakenect recording or a video; write weights.csv"};
	app.name("facekiosk analyze");
	std::string recording, video, outPath, statsPath, plotPath, measPath, model;
	int maxFrames = -1;
	Ablation ablation;
	pl::FacePipelineOptions options;
	auto *src = app.add_option_group("source");
	src->add_option("--recording", recording, "fakenect recording directory (INDEX.txt)");
	src->add_option("--video", video, "video file: RGB only (degraded), decoded by OpenCV");
	src->require_option(1);
	app.add_option("--out", outPath, "weights CSV to write")->required();
	app.add_option("--stats", statsPath, "per-stage timing JSON to write");
	app.add_option("--plot", plotPath, "PNG plot of the selected person's jawOpen, smile and blink");
	app.add_option("--measurements", measPath, "CSV of the raw geometric measurements per frame and person (diagnosis)");
	app.add_option("--max-frames", maxFrames, "stop after this many frames");
	app.add_option("--model", options.landmarkModelPath, "dlib 68-point model (.dat or .dat.bz2)");
	app.add_option("--fx", options.intrinsics.fx, "colour camera focal length, px (recordings)");
	app.add_option("--fy", options.intrinsics.fy, "colour camera focal length, px (recordings)");
	app.add_option("--cx", options.intrinsics.cx, "principal point x, px (recordings)");
	app.add_option("--cy", options.intrinsics.cy, "principal point y, px (recordings)");
	app.add_flag("--rgb-only", options.rgbOnly, "ignore the depth stream (the degraded path)");
	app.add_flag("--report-faceless-heads", options.reportFacelessHeads,
		     "also report head regions on which no face was ever found (before session 6)");
	app.add_option("--estimator", ablation.estimator, "range estimator: paper, minmax, median or median-trimmed (the default)")
		->check(CLI::IsMember({"paper", "minmax", "median", "median-trimmed"}));
	app.add_flag("--no-weighting", ablation.noWeighting, "ablation: every sample weighs 1");
	app.add_flag("--no-compensation", ablation.noCompensation, "ablation: no compensation samples");
	app.add_flag("--no-merging", ablation.noMerging, "ablation: a full sample set drops its oldest sample");
	std::string lift = "model";
	app.add_flag("!--frame-normaliser", options.stableNormaliser, "divide by each frame's inner eye distance (the paper's reading)");
	app.add_option("--lift", lift, "frontalisation: landmarks lifted onto the posed generic face (model) or to their own depth")
		->check(CLI::IsMember({"model", "depth"}));
	app.add_option("--pose-anchor-frames", options.poseAnchorFrames,
		       "frames whose rigid landmarks anchor the head frame (0: the generic head's ICP fit alone)");
	app.add_flag("!--no-pose-symmetry", options.poseAnchorSymmetry,
		     "do not correct the anchor's yaw and roll with the face's mirror symmetry");
	app.add_option("--pose-far-nostril-deg", options.poseAnchorFarNostrilDeg,
		       "turned further than this, the far nostrils leave the pose anchor's fit (0: never)");
	app.add_option("--min-span-fraction", options.expression.minSpanFraction, "a learned span never below this share of the prior's");
	app.add_option("--rest-side-min-span-fraction", options.expression.restSideMinSpanFraction,
		       "the same beyond a unidirectional measurement's rest (the eyelid's eyeWide side)");
	app.add_option("--dead-zone", options.expression.deadZone, "normalised values below this read as 0");
	app.add_option("--early-dead-zone", options.expression.earlyDeadZone,
		       "the dead zone is this much wider while a new person's own ranges are blended in (the default 0.2; 0: never, before session 10)");
	app.add_option("--smoothing", options.expression.smoothing, "EMA weight of the new frame's blendshape weights (with --one-euro-min-cutoff 0)");
	app.add_option("--one-euro-min-cutoff", options.expression.oneEuroMinCutoffHz,
		       "the weights' One Euro filter: cutoff (Hz) of a still weight (0: the fixed EMA --smoothing)");
	app.add_option("--one-euro-beta", options.expression.oneEuroBeta,
		       "the weights' One Euro filter: cutoff added per unit of weight speed (Hz per 1/s)");
	app.add_option("--one-euro-speed-cutoff", options.expression.oneEuroDerivativeCutoffHz,
		       "the weights' One Euro filter: cutoff (Hz) of the low-passed weight speed");
	app.add_option("--yaw-rest", options.expression.yawRest,
		       "true: the person's own rest per pose bin corrects a turned or pitched face's measurements (session 11; off by default)");
	app.add_option("--yaw-rest-min-frames", options.expression.yawRestMinFrames,
		       "frames the facing bin and the current pose's bin need before the per-pose rest corrects that pose");
	app.add_option("--yaw-rest-pitch-split", options.expression.yawRestPitchSplitDeg,
		       "the per-pose rest's bins are over pitch too, split at this many degrees (0: yaw only)");
	app.add_option("--measurement-smoothing", options.expression.measurementSmoothing, "EMA weight of the new measurement (1: none)");
	app.add_option("--spike-median", options.expression.spikeMedian,
		       "normalise the median of each measurement's last 3 frames (true/false; one frame of latency)");
	app.add_option("--spike-jump-sigmas", options.expression.spikeJumpSigmas,
		       "a step over this many noise sigmas waits one frame (0: off)");
	app.add_option("--noise-dead-zone", options.expression.noiseDeadZoneSigmas, "dead zone around rest in noise sigmas (0: off)");
	app.add_option("--noise-floor", options.expression.noiseFloor,
		       "the noise estimate never below this share of the prior range (0: the way before session 5)");
	app.add_option("--occlusion-hold-frames", options.expression.occlusionHoldFrames,
		       "an occluded measurement keeps its value this many frames, then relaxes towards rest");
	app.add_option("--occlusion-relax-frames", options.expression.occlusionRelaxFrames,
		       "time constant of that relaxation in frames (0: hold as long as the occlusion lasts, before session 6)");
	app.add_flag("!--no-crosstalk", options.expression.crosstalk,
		     "the key shapes' cross-talk into the other measurements is not subtracted (before session 9)");
	app.add_flag("!--no-crosstalk-pitch", options.expression.crosstalkPitch,
		     "the cross-talk model's pitched rows are not used (before session 15)");
	app.add_option("--crosstalk-min-span", options.expression.crosstalkMinSpanFraction,
		       "the smallest learned span of a cross-talk-corrected measurement, as a share of the prior's");
	app.add_option("--frown-span-share", options.expression.frownSpanShare,
		       "the corners' frown side's smallest span as a share of --crosstalk-min-span (0: --min-span-fraction)");
	app.add_option("--crosstalk-after-learning", options.expression.crosstalkAfterLearning,
		       "scale the cross-talk correction by how far the person's own ranges count (true/false)");
	app.add_flag("!--beyond-range-in-dead-zone", options.expression.beyondRangeReadsFull,
		     "ablation: a noise dead zone wider than the span reads a value beyond the range as 0 (before session 4)");
	app.add_option("--far-side-start-deg", options.expression.farSideStartDeg,
		       "|yaw| from which the far side's visibility falls below 1");
	app.add_option("--far-side-full-deg", options.expression.farSideFullDeg, "|yaw| at which the far side's visibility is 0");
	app.add_flag("--far-side-blend,!--no-far-side-blend", options.expression.farSideBlend,
		     "a far bilateral shape becomes v * own + (1 - v) * the near side's");
	app.add_flag("--far-side-damp-lateral,!--no-far-side-damp-lateral", options.expression.farSideDampLateral,
		     "mouthLeft/mouthRight scaled by the far side's visibility (--no-...: before session 4)");
	app.add_option("--far-side-sample-min-visibility", options.expression.farSideSampleMinVisibility,
		       "below this visibility the far side adds no range samples (0: off)");
	app.add_option("--noise-step-clamp", options.expression.noiseStepClamp,
		       "a frame-to-frame step enters the noise estimate clamped at this many sigmas");
	app.add_option("--occluded-landmarks", options.occludedLandmarks,
		       "hold the measurements while this many landmarks lie on an occluder (0: off)");
	app.add_option("--sample-coverage-min", options.sampleCoverageMin,
		       "with depth: frames with fewer landmarks on valid depth than this share add no sample (0: off)");
	app.add_option("--sample-coverage-full", options.sampleCoverageFull,
		       "with depth: frames from this share of landmarks on valid depth add samples at full weight");
	app.add_option("--normaliser-rate", options.normaliserRate,
		       "EMA rate of the inner eye distance after the first 30 frames (0: frozen, the default)");
	app.add_flag("!--lid-opening", options.definitions.upperLidFromBridge,
		     "ablation: eyelids as the lid opening |upper - lower| (the default: the upper lid against the bridge)");
	app.add_flag("!--box-from-bounds", options.rigidBox,
		     "ablation: the tracked face box follows all 68 points' bounds (the default: the rigid landmarks)");
	app.add_option("--box-pose-weight", options.boxPoseWeight,
		       "with depth, how far the tracked face box is pulled to the head pose's box (the default 1; 0: the landmarks' box, before session 10)");
	app.add_option("--box-deadband", options.boxDeadbandPx,
		       "the tracked face box keeps its place while every edge moves at most this many pixels (0: a new box every frame)")
		->check(CLI::Range(0, 64));
	app.add_option("--fit-boxes", options.fitBoxes, "each landmark fit is the mean of this many fits in shifted boxes (1-5; the default 3; 1: before session 10)")
		->check(CLI::Range(1, 5));
	app.add_option("--box-jitter", options.boxJitter, "--fit-boxes: the boxes' shift, a share of the box's size");
	app.add_option("--box-pose-yaw-start", options.boxPoseYawStartDeg, "head yaw (deg) from which the pose's box takes over (the default 0; 12 before session 10)");
	app.add_option("--box-pose-yaw-full", options.boxPoseYawFullDeg,
		       "head yaw (deg) from which the pose's box alone is used (<= start, the default: at every yaw; 20 before session 10)");
	app.add_flag("!--brow-height", options.definitions.browDistance,
		     "ablation: browDown from the brow's height above p27 (the default: its distance to p27)");
	app.add_flag("!--no-brow-refine", options.brows.enabled,
		     "keep dlib's brow points (the default moves them onto the brow's upper edge in the image, session 5)");
	app.add_flag("!--brow-from-bridge", options.definitions.browRigidReference,
		     "measure the brows against p27 (before session 5; the default: half the nose tip's height in the head frame)");
	app.add_option("--brow-nose-tip-weight", options.definitions.browNoseTipWeight,
		       "the brows' reference: this share of the nose tip's height in the head frame (0: the head frame alone)");
	app.add_option("--brow-search", options.brows.searchIed, "brow refinement: half-length of the profile, inner eye distances");
	app.add_option("--brow-strip", options.brows.stripIed, "brow refinement: half-width of the averaged strip, inner eye distances");
	app.add_option("--brow-edge", options.brows.edgeIed, "brow refinement: half-span of the edge difference, inner eye distances");
	app.add_option("--brow-min-contrast", options.brows.minContrast,
		       "brow refinement: grey levels the edge needs, else dlib's point stays");
	app.add_option("--brow-deviation", options.brows.maxDeviationIed,
		       "brow refinement: a point this far from its brow's median shift takes the median (inner eye distances)");
	app.add_flag("!--brow-ends-own-edge", options.brows.endsFollowNeighbour,
		     "brow refinement: the brows' outer ends look for their own edge (the default: they take their neighbour's shift)");
	app.add_option("--brow-inner-end-neighbour", options.brows.innerEndNeighbourWeight,
		       "brow refinement: the brows' inner ends take this share of their neighbour's shift (0: their own edge)");
	app.add_flag("!--no-brow-anchor", options.browAnchor,
		     "keep dlib's inner brow points on a turned face (the default searches their height at the person's own brow positions, session 8)");
	app.add_option("--brow-anchor-frames", options.browAnchorFrames,
		       "brow anchors: frames with depth whose brow points are averaged into the person's brow positions");
	app.add_flag("!--no-person-head-reference", options.personHeadReference,
		     "move a turned face's references towards the generic face's head-frame places (the default: the person's own, learnt facing the camera, session 12)");
	app.add_option("--person-reference-max-mouth-weight", options.personReferenceMaxMouthWeight,
		       "person's places: learnt only on frames whose mouth and jaw weights are all at most this (1: every frame; session 13)")
		->check(CLI::Range(0.0, 1.0));
	app.add_option("--person-mouth-depth", options.personMouthDepth,
		       "lift the mouth landmarks with the person's own depth there, learnt with their places, and use the pose-bias table's mouth rows fitted on that lift (default true since session 15; false: the generic face's depth)");
	app.add_option("--person-head-reference-frames", options.personHeadReferenceFrames,
		       "person's head reference: frames facing the camera with depth whose landmarks are averaged into it")
		->check(CLI::Range(1, 100000));
	app.add_option("--brow-anchor-points", options.browAnchorPoints,
		       "brow anchors: how many points of each brow, from its inner end, take the anchored search's height (1-5)")
		->check(CLI::Range(1, 5));
	app.add_option("--brow-anchor-search", options.browAnchorSearchIed,
		       "brow anchors: half-length of the search around the projected brow position, inner eye distances");
	app.add_flag("--brow-anchor-far-only", options.browAnchorFarOnly, "brow anchors: the far brow alone");
	app.add_option("--max-nose-jump", options.maxNoseOffPlaneM,
		       "with depth: a fit whose nose tip lies farther than this sideways from the person's mean holds the measurements, metres (0: never, before session 8)");
	app.add_option("--icp-robust-scale", options.icp.robustScaleM,
		       "ICP: residual scale of the pairs' robust weights, metres (0: equal weights, before session 8)");
	app.add_flag("!--icp-huber", options.icp.robustTukey, "ICP: Huber's weights (the default: Tukey's biweight)");
	app.add_flag("!--no-lid-refine", options.lids.enabled,
		     "keep dlib's upper-lid points (the default moves them onto the lid's edge in the image, each eye alone, session 7)");
	app.add_option("--lid-search", options.lids.searchIed, "lid refinement: half-length of the profile, inner eye distances");
	app.add_option("--lid-strip", options.lids.stripIed, "lid refinement: half-width of the averaged strip, inner eye distances");
	app.add_option("--lid-edge", options.lids.edgeIed, "lid refinement: half-span of the edge difference, inner eye distances");
	app.add_option("--lid-min-contrast", options.lids.minContrast, "lid refinement: grey levels the edge needs");
	app.add_option("--lid-topmost-share", options.lids.topmostShare,
		       "lid refinement: the uppermost edge with this share of the strongest is taken (0: the strongest)");
	app.add_option("--lid-edge-offset", options.lids.edgeOffsetIed,
		       "lid refinement with --lid-offset-rate 0: the point is placed this far below the edge (ied)");
	app.add_option("--lid-offset-rate", options.lids.offsetRate,
		       "lid refinement: EMA rate of the person's edge offset from dlib's points, taken off (0: the fixed --lid-edge-offset)");
	app.add_option("--lid-offset-gate", options.lids.offsetGateIed,
		       "lid refinement: each frame teaches the person's mean edge offset its own clamped to this far from the mean (ied; 0: unclamped)");
	app.add_option("--lid-offset-gate-frames", options.lids.offsetGateFrames,
		       "lid refinement: --lid-offset-gate applies after this many frames of the person");
	app.add_option("--lid-closing-blink", options.lids.closingBlinkWeight,
		       "lid refinement: an eye whose last eyeBlink weight is above this does not teach the person's mean offset (the default 0.3; 0: every frame, before session 10)");
	app.add_option("--brow-edge-offset", options.brows.edgeOffsetIed,
		       "brow refinement: the point is placed this far below the edge (inner eye distances)");
	app.add_option("--brow-min-ied-px", options.brows.minIedPx,
		       "brow refinement: faces with a smaller inner eye distance (pixels) keep dlib's brows (0: any size)");
	app.add_option("--brow-min-points", options.brows.minPointsPerBrow,
		       "brow refinement: fewer of a brow's 5 points on an edge keep dlib's brow");
	app.add_flag("--lip-refine,!--no-lip-refine", options.lips.enabled,
		     "move the outer mouth corners to where the image's lip colour ends (--no-lip-refine: dlib's corners)");
	app.add_option("--lip-end-fraction", options.lips.endFraction,
		       "lip refiner: a corner is where the lip band thins below this share of its inner thickness");
	app.add_option("--lip-min-contrast", options.lips.minContrast,
		       "lip refiner: lip minus skin pseudo-hue R/(R+G) below this keeps dlib's corners");
	app.add_option("--lip-max-shift", options.lips.maxShiftFraction,
		       "lip refiner: a corner moved farther than this share of the mouth width keeps dlib's");
	app.add_flag("!--corner-from-lip-line", options.definitions.cornerFromHead,
		     "ablation: the mouth corners' heights against dlib's inner lip line (the default: the head frame)");
	app.add_option("--corner-jaw-factor", options.definitions.cornerJawFactor,
		       "head-frame corner heights: the share of the lip opening taken out as the jaw's drop");
	app.add_flag("--mouth-head-at-yaw-only,!--mouth-head-always", options.definitions.mouthHeadAtYawOnly,
		     "the head-frame corner heights and half widths only on a turned face (the default), or always");
	app.add_option("--refined-corner-jaw-factor", options.definitions.refinedCornerJawFactor,
		       "the same for a mouth corner refined from the image");
	app.add_option("--lid-head-weight", options.definitions.lidHeadWeight,
		       "eyelids: on a turned face this share of p28 as their reference is replaced by the head frame (0: before session 6)");
	app.add_option("--brow-head-weight", options.definitions.browHeadWeight,
		       "brows: on a turned face this share of the nose reference is replaced by the head frame (0, the default: the nose)");
	app.add_option("--brow-far-head-weight", options.definitions.browFarHeadWeight,
		       "brows: the same for the far brow of a turned face alone");
	app.add_option("--brow-near-eye-corner-weight", options.definitions.browNearEyeCornerWeight,
		       "brows: on a turned face this share of the near brow's sideways reference comes from the inner eye corners, not p27 (0: p27, before session 14)");
	app.add_option("--half-width-turn-start", options.definitions.halfWidthTurnStartDegS,
		       "half widths: the head-frame midline blends in from this rate of turn, deg/s (a full rate at or below it: off, before session 15)");
	app.add_option("--half-width-turn-full", options.definitions.halfWidthTurnFullDegS,
		       "half widths: ... to the full head-frame midline at this rate of turn, deg/s");
	app.add_option("--upper-lip-head-weight", options.definitions.upperLipHeadWeight,
		       "upper lip: on a turned face this share of p33 as its reference is replaced by the head frame (0: before session 6)");
	app.add_flag("!--half-width-from-p33", options.definitions.halfWidthFromHead,
		     "ablation: the mouth's half widths against p33 (the default: the head frame's mid-plane)");
	app.add_flag("--lip-refine-both", options.lips.bothCorners,
		     "ablation: refine both mouth corners at any yaw (the default: the far corner of a turned head)");
	app.add_option("--lip-offset-rate", options.lips.offsetRate,
		       "lip refiner: EMA rate of the refined corner's mean displacement, taken off (0: the refined point itself)");
	app.add_option("--lip-start-deg", options.lips.startDeg, "lip refiner: |yaw| (deg) from which the far corner is refined");
	app.add_option("--lip-full-deg", options.lips.fullDeg, "lip refiner: |yaw| (deg) from which the far corner is refined fully");
	bool noPoseBias = false;
	app.add_flag("--no-pose-bias", noPoseBias,
		     "keep the neutral bias at the head's yaw, pitch and size in the measurements (before session 6; refitting needs it)");
	app.add_flag("!--no-pose-bias-pose", options.poseBias.pose, "ablation: no yaw and pitch terms of the bias model");
	app.add_flag("--pose-bias-size", options.poseBias.size,
		     "also correct the bias's face size terms (off by default: they over-corrected distance.json's far eyelids)");
	try {
		app.parse(argc, argv);
	} catch (const CLI::ParseError &e) {
		return app.exit(e) ? 2 : 0;
	}
	applyAblation(ablation, &options);
	if (noPoseBias)
		options.poseBias.pose = options.poseBias.size = false;
	options.expression.measurements = pl::ExpressionOptions::defaultMeasurementConfigs(options.definitions);
	options.liftOnModel = lift == "model";

	std::FILE *out = std::fopen(outPath.c_str(), "w");
	if (!out) {
		std::fprintf(stderr, "facekiosk analyze: cannot write %s\n", outPath.c_str());
		return 1;
	}
	writeHeader(out);
	std::FILE *meas = nullptr;
	if (!measPath.empty()) {
		meas = std::fopen(measPath.c_str(), "w");
		if (!meas) {
			std::fprintf(stderr, "facekiosk analyze: cannot write %s\n", measPath.c_str());
			std::fclose(out);
			return 1;
		}
		writeMeasurementHeader(meas);
	}
	Timings timings;
	Trace trace;
	double fps = 30.0;
	const int rc = recording.empty() ? analyzeVideo(video, options, out, &timings, &trace, meas, maxFrames, &fps)
					 : analyzeRecording(recording, options, out, &timings, &trace, meas, maxFrames);
	std::fclose(out);
	if (meas)
		std::fclose(meas);
	if (rc)
		return rc;
	if (!statsPath.empty() && writeStats(statsPath, timings))
		return 1;
	if (!plotPath.empty()) {
		const std::string name = std::filesystem::path(recording.empty() ? video : recording).filename().string();
		if (writePlot(plotPath, trace, fps, name + ": selected person, " + std::to_string(trace.jaw.size()) + " frames"))
			return 1;
	}
	return 0;
}

} /* namespace facekiosk::appliance::cli */
