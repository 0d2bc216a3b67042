/* The vision pipeline and the GL avatars behind the appliance's interfaces. */
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <optional>

#include "appliance/log.h"
#include "appliance/synthetic.h"
#include "appliance/wiring.h"
#include "pipeline/avatar/avatar_package.h"
#include "pipeline/avatar/avatar_renderer.h"
#include "pipeline/avatar/default_avatars.h"
#include "pipeline/face/face_pipeline.h"

namespace facekiosk::appliance {

namespace {

class FaceExpressionSource : public ExpressionSource
{
public:
	explicit FaceExpressionSource(const Config &config) : config_(config) {}

	int configure(int width, int height) override
	{
		pipeline::FacePipelineOptions o;
		o.width = width;
		o.height = height;
		pipeline_ = pipeline::FacePipeline::create(o);
		return pipeline_ ? 0 : -EINVAL;
	}

	bool process(const SensorFrame &frame, PipelineResult *out) noexcept override
	{
		pipeline::FaceFrame f;
		f.rgb = frame.rgb.data();
		f.depthMm = frame.depthMm.data();
		f.width = frame.width;
		f.height = frame.height;
		f.timestampUs = frame.capturedNs / 1000;
		const pipeline::FaceResult &r = pipeline_->process(f);
		int n = std::min({r.personCount, kMaxTracks, static_cast<int>(r.people.size())});
		out->count = n;
		out->selected = -1;
		for (int i = 0; i < n; ++i) {
			const pipeline::PersonResult &p = r.people[i];
			Track &t = out->tracks[i];
			t.id = p.id;
			t.headPositionM = {p.pose.translationM.x(), p.pose.translationM.y(), p.pose.translationM.z()};
			t.headRotationRad = {p.pose.yawRad(), p.pose.pitchRad(), p.pose.rollRad()};
			t.weights = p.weights;
			t.learning = false;
			if (p.id == r.selectedId)
				out->selected = i;
		}
		return true;
	}

	void selectNext() override { pipeline_->selectNext(); }
	void selectPrevious() override { pipeline_->selectPrevious(); }
	void restartLearning() override { pipeline_->reset(); }

private:
	Config config_;
	std::unique_ptr<pipeline::FacePipeline> pipeline_;
};

/* One slot per configured name: the 2D built-in avatar or a GL AvatarRenderer. */
class MixedAvatarView : public AvatarView
{
public:
	explicit MixedAvatarView(const Config &config) : config_(config), builtin_(config.avatar.names) {}

	int configure(int width, int height) override
	{
		int ret = builtin_.configure(width, height);
		if (ret < 0)
			return ret;
		/*
		 * One llvmpipe rasteriser thread beside the render thread (docs/threading.md, "Priorities"): the
		 * draw then needs one core, and the other stays free for the pipeline and the USB thread, so that
		 * the stages do not stretch each other's times. Set before the first GL context; an operator's
		 * own LP_NUM_THREADS wins.
		 */
		setenv("LP_NUM_THREADS", "1", 0);
		const std::vector<std::string> defaults = pipeline::defaultAvatarNames();
		for (const std::string &name : config_.avatar.names) {
			if (name == "builtin") {
				gl_.push_back(nullptr);
				continue;
			}
			std::optional<pipeline::Avatar> avatar;
			const std::filesystem::path package = avatarPackagePath(config_.avatar.directory, name);
			const bool isDefault = std::find(defaults.begin(), defaults.end(), name) != defaults.end();
			if (!package.empty() || !isDefault) {
				/* A package gone since validation: the reader's error names the path it tried. */
				const std::filesystem::path path =
					package.empty() ? std::filesystem::path(config_.avatar.directory) / name : package;
				std::string error;
				avatar = pipeline::readAvatarPackage(path, &error);
				if (!avatar)
					log().error("avatar.names: cannot read avatar '{}': {}", name, error);
			}
			/* A default avatar whose installed package (made at build time) is absent or unreadable is
			 * generated from code: the same avatar, about a second of CPU at start instead of milliseconds. */
			if (!avatar && isDefault) {
				log().info("avatar.names: generating the default avatar '{}' (no readable package in {})", name,
					   config_.avatar.directory);
				avatar = pipeline::buildDefaultAvatar(name);
			}
			/* Documented fallback: an avatar that cannot be built or drawn shows as the built-in one, so
			 * the kiosk keeps running (the error is logged where it was detected). */
			std::unique_ptr<pipeline::AvatarRenderer> r;
			if (avatar)
				r = pipeline::AvatarRenderer::create(*avatar, width, height);
			if (r)
				r->setMirror(config_.display.mirror);
			else
				log().warn("avatar.names: '{}' shows as the built-in avatar", name);
			gl_.push_back(std::move(r));
		}
		return 0;
	}

	int avatarCount() const override { return static_cast<int>(config_.avatar.names.size()); }
	std::string_view avatarName(int index) const override { return config_.avatar.names.at(index); }

	int selectAvatar(int index) override
	{
		if (index < 0 || index >= avatarCount())
			return -EINVAL;
		selected_ = index;
		return builtin_.selectAvatar(index);
	}

	int render(const Track &track, std::span<uint8_t> rgba) noexcept override
	{
		pipeline::AvatarRenderer *r = selected_ < static_cast<int>(gl_.size()) ? gl_[selected_].get() : nullptr;
		if (!r)
			return builtin_.render(track, rgba);
		r->setWeights(track.weights);
		/* Rotation only, clamped: the avatar stays framed in the middle of the screen whatever the
		 * distance, and a wild pose does not turn it away from the visitors. */
		const std::array<float, 3> turn = avatarRotationRad(track);
		r->setHeadPose(turn[0], turn[1], turn[2], {0, 0, 0});
		return r->render(rgba);
	}

private:
	Config config_;
	BuiltinAvatarView builtin_;
	std::vector<std::unique_ptr<pipeline::AvatarRenderer>> gl_;
	int selected_ = 0;
};

} /* namespace */

std::vector<std::string> embeddedAvatarNames()
{
	std::vector<std::string> names{"builtin"};
	for (const std::string &n : pipeline::defaultAvatarNames())
		names.push_back(n);
	return names;
}

std::unique_ptr<AvatarView> createAvatarView(const Config &config)
{
	return std::make_unique<MixedAvatarView>(config);
}

std::unique_ptr<ExpressionSource> createFaceExpressionSource(const Config &config)
{
	return std::make_unique<FaceExpressionSource>(config);
}

} /* namespace facekiosk::appliance */
