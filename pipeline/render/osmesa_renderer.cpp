/*
 * The OSMesa backend of pipeline::Renderer: GL 3.3 core on llvmpipe, drawing into a framebuffer object
 * (colour RGBA8 + linear depth R32F + a depth buffer) that glReadPixels copies out. This is the only
 * file of the project that includes GL/osmesa.h (the layering test checks it).
 */
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>

#include <algorithm>
#include <limits>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "pipeline/log.h"
#include "pipeline/render/materials.h"
#include "pipeline/render/renderer.h"

namespace facekiosk::pipeline {

namespace {

/*
 * Every GL entry point goes through a pointer from OSMesaGetProcAddress, as core profiles require.
 * The prototypes (GL_GLEXT_PROTOTYPES) are only used for their types.
 */
#define FACEKIOSK_GL_FUNCTIONS(X) \
	X(glActiveTexture) X(glAttachShader) X(glBindBuffer) X(glBindFramebuffer) X(glBindRenderbuffer) \
	X(glBindVertexArray) X(glBufferData) X(glBufferSubData) X(glCheckFramebufferStatus) X(glClear) \
	X(glClearBufferfv) X(glClearColor) X(glCompileShader) X(glCreateProgram) X(glCreateShader) \
	X(glDeleteBuffers) X(glDeleteFramebuffers) X(glDeleteProgram) X(glDeleteRenderbuffers) \
	X(glDeleteShader) X(glDeleteVertexArrays) X(glDepthFunc) X(glDisable) X(glDrawBuffers) \
	X(glDrawElements) X(glEnable) X(glEnableVertexAttribArray) X(glFinish) X(glFlush) X(glFramebufferRenderbuffer) \
	X(glGenBuffers) X(glGenFramebuffers) X(glGenRenderbuffers) X(glGenVertexArrays) X(glGetError) \
	X(glGetProgramInfoLog) X(glGetProgramiv) X(glGetShaderInfoLog) X(glGetShaderiv) X(glGetString) \
	X(glGetUniformLocation) X(glLinkProgram) X(glPixelStorei) X(glReadBuffer) X(glReadPixels) \
	X(glRenderbufferStorage) X(glShaderSource) X(glUniform1f) X(glUniformMatrix3fv) \
	X(glUniformMatrix4fv) X(glUseProgram) X(glVertexAttribPointer) X(glViewport) X(glBindAttribLocation) \
	X(glBindFragDataLocation) X(glGenTextures) X(glBindTexture) X(glTexBuffer) X(glDeleteTextures) \
	X(glUniform1fv) X(glUniform1i) X(glUniform3fv) X(glVertexAttribIPointer) X(glFrontFace) X(glCullFace)

struct Gl {
#define FACEKIOSK_GL_MEMBER(name) decltype(&::name) name = nullptr;
	FACEKIOSK_GL_FUNCTIONS(FACEKIOSK_GL_MEMBER)
#undef FACEKIOSK_GL_MEMBER

	bool load()
	{
		bool ok = true;
#define FACEKIOSK_GL_LOAD(fn)                                                                   \
	fn = reinterpret_cast<decltype(&::fn)>(OSMesaGetProcAddress(#fn));                      \
	if (!fn) {                                                                              \
		log().error("renderer: OSMesa has no {}", #fn);                                 \
		ok = false;                                                                     \
	}
		FACEKIOSK_GL_FUNCTIONS(FACEKIOSK_GL_LOAD)
#undef FACEKIOSK_GL_LOAD
		return ok;
	}
};

/*
 * The shaders come in variants (prefix defines): MORPH mixes blendshapes in the vertex shader, per
 * vertex, from a texture buffer (two texels per entry: position delta + shape index, normal delta);
 * GLOSSY draws the glossy materials (eyes, teeth), whose sharp highlight is lit per pixel; DEPTH also
 * writes the metric depth. Everything else is lit and sRGB-encoded per vertex and its fragment shader
 * only passes the colour on: llvmpipe runs both sides of a branch for every pixel, so a per-pixel
 * highlight in the one shader cost every skin pixel its normalize() and pow().
 */
constexpr int kMaxMorphShapes = 128;
constexpr const char *kVertexShader = R"(
in vec3 aPosition;
in vec3 aNormal;
in vec3 aColor;
in vec2 aSpecular;
uniform mat4 uModelToCamera;
uniform mat3 uNormalToCamera;
uniform mat4 uProjection;
#ifdef MORPH
in uvec2 aMorphRange;
uniform samplerBuffer uMorphDeltas;
uniform float uMorphWeights[128];
#endif
uniform float uLightIntensity;
uniform vec3 uKeyLight;     /* towards the key light, camera space, unit length */
uniform vec3 uLightWeights; /* ambient, key, fill */
#ifdef GLOSSY
out vec3 vPosCam;
out vec3 vNormalCam;
flat out vec2 vGloss;
#endif
#ifdef DEPTH
out float vDepthM;
#endif
out vec3 vColor; /* GLOSSY: linear, lit without the highlight; otherwise lit and sRGB-encoded */

/*
 * A key light from the upper left, a fill from the right and a soft rim from behind-above, lit per
 * vertex (the avatars' triangles cover a few pixels each, so this looks the same as per pixel at a
 * fraction of the cost).
 */
const vec3 kFill = normalize(vec3(0.7, 0.05, 0.55));
const vec3 kRim = normalize(vec3(0.1, 0.6, -0.8));

void main()
{
	vec3 position = aPosition;
	vec3 normal = aNormal;
#ifdef MORPH
	for (uint e = aMorphRange.x; e < aMorphRange.x + aMorphRange.y; ++e) {
		vec4 d = texelFetch(uMorphDeltas, int(2u * e));
		float w = uMorphWeights[int(d.w)];
		position += w * d.xyz;
		normal += w * texelFetch(uMorphDeltas, int(2u * e + 1u)).xyz;
	}
#endif
	vec4 p = uModelToCamera * vec4(position, 1.0);
	vec3 normalCam = uNormalToCamera * normal;
	gl_Position = uProjection * p;
#ifdef DEPTH
	vDepthM = -p.z;
#endif

	vec3 n = normalize(normalCam);
	vec3 v = normalize(-p.xyz);
	if (dot(n, v) < 0.0)
		n = -n; /* two-sided: inner surfaces (mouth interior) are lit from the viewer's side */
	float key = max(dot(n, uKeyLight), 0.0);
	float fill = max(dot(n, kFill), 0.0);
	float facing = 1.0 - max(dot(n, v), 0.0);
	float rim = facing * facing * facing * 0.25;
	float diffuse = uLightWeights.x + uLightWeights.y * key + uLightWeights.z * fill + rim + 0.15 * max(dot(n, kRim), 0.0);
#ifdef GLOSSY
	vPosCam = p.xyz;
	vNormalCam = normalCam;
	vGloss = aSpecular;
	vColor = uLightIntensity * aColor * diffuse;
#else
	float spec = aSpecular.x * pow(max(dot(n, normalize(uKeyLight + v)), 0.0), aSpecular.y) * step(0.0, dot(n, uKeyLight));
	vec3 c = uLightIntensity * (aColor * diffuse + vec3(spec));
	/* c^(1/2.2) to within 3/255 as s (1.14 - 0.14 s), s = sqrt(c); per vertex, like the lighting. */
	vec3 s = sqrt(clamp(c, 0.0, 1.0));
	vColor = s * (1.14 - 0.14 * s);
#endif
}
)";

/* The sRGB-encoded colour out; the second output is the metric depth along the optical axis. */
constexpr const char *kFragmentShader = R"(
in vec3 vColor;
#ifdef GLOSSY
in vec3 vPosCam;
in vec3 vNormalCam;
flat in vec2 vGloss;
uniform float uLightIntensity;
uniform vec3 uKeyLight;
#endif
#ifdef DEPTH
in float vDepthM;
out float fragDepthM;
#endif
out vec4 fragColor;
void main()
{
#ifdef GLOSSY
	vec3 n = normalize(vNormalCam);
	vec3 v = normalize(-vPosCam);
	if (dot(n, v) < 0.0)
		n = -n;
	float spec = vGloss.x * pow(max(dot(n, normalize(uKeyLight + v)), 0.0), vGloss.y) * step(0.0, dot(n, uKeyLight));
	vec3 s = sqrt(clamp(vColor + vec3(uLightIntensity * spec), 0.0, 1.0));
	fragColor = vec4(s * (1.14 - 0.14 * s), 1.0);
#else
	fragColor = vec4(vColor, 1.0);
#endif
#ifdef DEPTH
	fragDepthM = vDepthM;
#endif
}
)";

enum Attribute : GLuint { kPosition = 0, kNormal = 1, kColor = 2, kSpecular = 3, kMorphRange = 4 };

struct Program {
	GLuint id = 0;
	GLint uModelToCamera = -1;
	GLint uNormalToCamera = -1;
	GLint uProjection = -1;
	GLint uLightIntensity = -1;
	GLint uKeyLight = -1;
	GLint uLightWeights = -1;
	GLint uMorphWeights = -1;
};

/* Program variants, indexed by these bits (the shaders' prefix defines). */
constexpr unsigned kMorphBit = 1, kGlossyBit = 2, kDepthBit = 4, kProgramVariants = 8;

/*
 * A mesh's triangles in four runs, so that each run is one draw call: one-sided matte, two-sided
 * matte, two-sided glossy, one-sided glossy. Matte and glossy runs are each contiguous (one program
 * each), and so are the two-sided ones (drawn without culling).
 */
enum TriangleRun : size_t { kOneSidedMatte, kTwoSidedMatte, kTwoSidedGlossy, kOneSidedGlossy, kRuns };

struct GpuMesh {
	GLuint vao = 0;
	GLuint positions = 0;
	GLuint normals = 0;
	GLuint colors = 0;
	GLuint specular = 0;
	GLuint indices = 0;
	std::array<GLsizei, kRuns + 1> runStart{}; /* index offsets of the TriangleRun runs */
	bool closed = false; /* has materials: its one-sided triangles may be culled */
	size_t vertexCount = 0;
	/* GPU mixing (setMorphTargets) */
	GLuint morphRange = 0;
	GLuint morphBuffer = 0;
	GLuint morphTexture = 0;
	size_t morphShapes = 0;
	std::array<float, kMaxMorphShapes> morphWeights{};
};

/* Materials whose sharp highlight is lit per pixel (eyes, teeth). */
bool glossy(uint8_t material)
{
	return material < static_cast<uint8_t>(Material::Count) && kMaterialLooks[material].shininess >= 50.0f;
}

/* Surfaces seen from either side: the mouth's inside, teeth, tongue, the lips rolling into the mouth. */
bool twoSided(uint8_t material)
{
	switch (static_cast<Material>(material)) {
	case Material::MouthInterior:
	case Material::Teeth:
	case Material::Tongue:
	case Material::Lips:
		return true;
	default:
		return false;
	}
}

/* Per-vertex normals by area-weighted face normals: used when a mesh comes without normals. */
void computeNormals(std::span<const std::array<float, 3>> p, std::span<const std::array<uint32_t, 3>> tris,
		    std::vector<std::array<float, 3>> &out)
{
	out.assign(p.size(), {0, 0, 0});
	for (const auto &t : tris) {
		const auto &a = p[t[0]], &b = p[t[1]], &c = p[t[2]];
		float e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
		float e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
		float n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
		for (uint32_t v : t)
			for (int k = 0; k < 3; ++k)
				out[v][k] += n[k];
	}
	for (auto &n : out) {
		float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
		if (l > 0)
			for (float &x : n)
				x /= l;
	}
}

class OsmesaRenderer : public Renderer
{
public:
	static std::unique_ptr<OsmesaRenderer> create(int maxWidth, int maxHeight, const RendererOptions &options);
	~OsmesaRenderer() override;

	int addMesh(const Mesh &mesh) override;
	int updateVertices(int meshId, std::span<const std::array<float, 3>> positions,
			   std::span<const std::array<float, 3>> normals) override;
	int setMorphTargets(int meshId, const MorphTargets &targets) override;
	int setMorphWeights(int meshId, std::span<const float> weights) override;
	int render(const RenderParams &params, std::span<const DrawItem> items, const RenderOutput &out) override;

private:
	OsmesaRenderer() = default;
	int init(int maxWidth, int maxHeight);
	GLuint compile(GLenum type, const char *prefix, const char *source);
	int link(Program &p, unsigned bits);
	void makeCurrent();

	OSMesaContext context_ = nullptr;
	std::vector<uint8_t> dummyBuffer_; /* OSMesa wants a bound buffer; we draw into the FBO */
	Gl gl_;
	std::array<Program, kProgramVariants> programs_;
	GLuint fbo_ = 0;
	GLuint colorRb_ = 0;
	GLuint depthMRb_ = 0;
	GLuint depthRb_ = 0;
	int maxWidth_ = 0;
	int maxHeight_ = 0;
	std::vector<GpuMesh> meshes_;
	std::vector<std::array<float, 3>> normalScratch_;
	bool directOutput_ = true; /* RendererOptions::readBack = false */
	bool cullBackFaces_ = false;
	int drawSplits_ = 0;
};

std::unique_ptr<OsmesaRenderer> OsmesaRenderer::create(int maxWidth, int maxHeight, const RendererOptions &options)
{
	std::unique_ptr<OsmesaRenderer> r(new OsmesaRenderer());
	r->directOutput_ = !options.readBack;
	r->cullBackFaces_ = options.cullBackFaces;
	if (options.drawSplits < 0 || options.drawSplits > 64) {
		log().error("renderer: drawSplits {} out of range (0 to 64)", options.drawSplits);
		return nullptr;
	}
	r->drawSplits_ = options.drawSplits;
	if (r->init(maxWidth, maxHeight) < 0)
		return nullptr;
	return r;
}

void OsmesaRenderer::makeCurrent()
{
	/* Cheap when already current; needed when several renderers share a thread. */
	if (OSMesaGetCurrentContext() != context_)
		OSMesaMakeCurrent(context_, dummyBuffer_.data(), GL_UNSIGNED_BYTE, 4, 4);
}

GLuint OsmesaRenderer::compile(GLenum type, const char *prefix, const char *source)
{
	GLuint s = gl_.glCreateShader(type);
	const char *sources[2] = {prefix, source};
	gl_.glShaderSource(s, 2, sources, nullptr);
	gl_.glCompileShader(s);
	GLint ok = 0;
	gl_.glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
	if (!ok) {
		char info[1024] = {};
		gl_.glGetShaderInfoLog(s, sizeof(info), nullptr, info);
		log().error("renderer: shader does not compile: {}", info);
		gl_.glDeleteShader(s);
		return 0;
	}
	return s;
}

int OsmesaRenderer::link(Program &p, unsigned bits)
{
	const bool morph = bits & kMorphBit;
	std::string prefix = "#version 330 core\n";
	if (morph)
		prefix += "#define MORPH 1\n";
	if (bits & kGlossyBit)
		prefix += "#define GLOSSY 1\n";
	if (bits & kDepthBit)
		prefix += "#define DEPTH 1\n";
	GLuint vs = compile(GL_VERTEX_SHADER, prefix.c_str(), kVertexShader);
	GLuint fs = compile(GL_FRAGMENT_SHADER, prefix.c_str(), kFragmentShader);
	if (!vs || !fs)
		return -EINVAL;
	p.id = gl_.glCreateProgram();
	gl_.glAttachShader(p.id, vs);
	gl_.glAttachShader(p.id, fs);
	gl_.glBindAttribLocation(p.id, kPosition, "aPosition");
	gl_.glBindAttribLocation(p.id, kNormal, "aNormal");
	gl_.glBindAttribLocation(p.id, kColor, "aColor");
	gl_.glBindAttribLocation(p.id, kSpecular, "aSpecular");
	if (morph)
		gl_.glBindAttribLocation(p.id, kMorphRange, "aMorphRange");
	gl_.glBindFragDataLocation(p.id, 0, "fragColor");
	if (bits & kDepthBit)
		gl_.glBindFragDataLocation(p.id, 1, "fragDepthM");
	gl_.glLinkProgram(p.id);
	gl_.glDeleteShader(vs);
	gl_.glDeleteShader(fs);
	GLint ok = 0;
	gl_.glGetProgramiv(p.id, GL_LINK_STATUS, &ok);
	if (!ok) {
		char info[1024] = {};
		gl_.glGetProgramInfoLog(p.id, sizeof(info), nullptr, info);
		log().error("renderer: shader program does not link: {}", info);
		return -EINVAL;
	}
	p.uModelToCamera = gl_.glGetUniformLocation(p.id, "uModelToCamera");
	p.uNormalToCamera = gl_.glGetUniformLocation(p.id, "uNormalToCamera");
	p.uProjection = gl_.glGetUniformLocation(p.id, "uProjection");
	p.uLightIntensity = gl_.glGetUniformLocation(p.id, "uLightIntensity");
	p.uKeyLight = gl_.glGetUniformLocation(p.id, "uKeyLight");
	p.uLightWeights = gl_.glGetUniformLocation(p.id, "uLightWeights");
	if (morph) {
		p.uMorphWeights = gl_.glGetUniformLocation(p.id, "uMorphWeights");
		gl_.glUseProgram(p.id);
		gl_.glUniform1i(gl_.glGetUniformLocation(p.id, "uMorphDeltas"), 0);
		gl_.glUseProgram(0);
	}
	return 0;
}

int OsmesaRenderer::init(int maxWidth, int maxHeight)
{
	if (maxWidth <= 0 || maxHeight <= 0 || maxWidth > 8192 || maxHeight > 8192) {
		log().error("renderer: invalid maximum size {}x{}", maxWidth, maxHeight);
		return -EINVAL;
	}
	maxWidth_ = maxWidth;
	maxHeight_ = maxHeight;
	const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
			       OSMESA_PROFILE, OSMESA_CORE_PROFILE, OSMESA_CONTEXT_MAJOR_VERSION, 3,
			       OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
	context_ = OSMesaCreateContextAttribs(attribs, nullptr);
	if (!context_) {
		log().error("renderer: OSMesaCreateContextAttribs (GL 3.3 core) failed");
		return -ENODEV;
	}
	dummyBuffer_.assign(4 * 4 * 4, 0);
	if (!OSMesaMakeCurrent(context_, dummyBuffer_.data(), GL_UNSIGNED_BYTE, 4, 4)) {
		log().error("renderer: OSMesaMakeCurrent failed");
		return -ENODEV;
	}
	if (!gl_.load())
		return -ENOSYS;
	log().debug("renderer: {} / {}", reinterpret_cast<const char *>(gl_.glGetString(GL_RENDERER)),
		    reinterpret_cast<const char *>(gl_.glGetString(GL_VERSION)));

	for (unsigned bits = 0; bits < kProgramVariants; ++bits)
		if (int ret = link(programs_[bits], bits); ret < 0)
			return ret;

	gl_.glGenFramebuffers(1, &fbo_);
	gl_.glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
	GLuint rbs[3];
	gl_.glGenRenderbuffers(3, rbs);
	colorRb_ = rbs[0];
	depthMRb_ = rbs[1];
	depthRb_ = rbs[2];
	gl_.glBindRenderbuffer(GL_RENDERBUFFER, colorRb_);
	gl_.glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, maxWidth, maxHeight);
	gl_.glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, colorRb_);
	gl_.glBindRenderbuffer(GL_RENDERBUFFER, depthMRb_);
	gl_.glRenderbufferStorage(GL_RENDERBUFFER, GL_R32F, maxWidth, maxHeight);
	gl_.glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT1, GL_RENDERBUFFER, depthMRb_);
	gl_.glBindRenderbuffer(GL_RENDERBUFFER, depthRb_);
	gl_.glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, maxWidth, maxHeight);
	gl_.glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, depthRb_);
	if (gl_.glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
		log().error("renderer: framebuffer {}x{} incomplete", maxWidth, maxHeight);
		return -ENOMEM;
	}
	const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1};
	gl_.glDrawBuffers(2, bufs);
	gl_.glEnable(GL_DEPTH_TEST);
	gl_.glDepthFunc(GL_LESS);
	gl_.glDisable(GL_CULL_FACE);
	gl_.glPixelStorei(GL_PACK_ALIGNMENT, 1);
	if (GLenum e = gl_.glGetError(); e != GL_NO_ERROR) {
		log().error("renderer: GL error 0x{:x} during set-up", e);
		return -EIO;
	}
	return 0;
}

OsmesaRenderer::~OsmesaRenderer()
{
	if (!context_)
		return;
	if (gl_.glDeleteBuffers) {
		makeCurrent();
		for (GpuMesh &m : meshes_) {
			GLuint b[7] = {m.positions, m.normals, m.colors, m.specular, m.indices, m.morphRange, m.morphBuffer};
			gl_.glDeleteBuffers(7, b);
			gl_.glDeleteTextures(1, &m.morphTexture);
			gl_.glDeleteVertexArrays(1, &m.vao);
		}
		GLuint rbs[3] = {colorRb_, depthMRb_, depthRb_};
		gl_.glDeleteRenderbuffers(3, rbs);
		gl_.glDeleteFramebuffers(1, &fbo_);
		for (const Program &p : programs_)
			gl_.glDeleteProgram(p.id);
	}
	OSMesaDestroyContext(context_);
}

int OsmesaRenderer::addMesh(const Mesh &mesh)
{
	const size_t n = mesh.positions.size();
	if (n == 0 || mesh.triangles.empty() || (!mesh.normals.empty() && mesh.normals.size() != n) ||
	    (!mesh.colors.empty() && mesh.colors.size() != n) ||
	    (!mesh.materials.empty() && mesh.materials.size() != mesh.triangles.size())) {
		log().error("renderer: mesh with {} vertices, {} normals, {} colours, {} triangles, {} materials is inconsistent",
			    n, mesh.normals.size(), mesh.colors.size(), mesh.triangles.size(), mesh.materials.size());
		return -EINVAL;
	}
	for (const auto &t : mesh.triangles) {
		if (t[0] >= n || t[1] >= n || t[2] >= n) {
			log().error("renderer: triangle index out of range ({} vertices)", n);
			return -EINVAL;
		}
	}
	/* A vertex takes the material of (the last) triangle that uses it. */
	std::vector<uint8_t> vertexMaterial(n, static_cast<uint8_t>(Material::Skin));
	for (size_t t = 0; t < mesh.materials.size(); ++t) {
		uint8_t m = mesh.materials[t] < static_cast<uint8_t>(Material::Count) ? mesh.materials[t] : 0;
		for (uint32_t v : mesh.triangles[t])
			vertexMaterial[v] = m;
	}
	std::vector<std::array<float, 3>> colors = mesh.colors;
	if (colors.empty()) {
		colors.resize(n);
		for (size_t v = 0; v < n; ++v)
			colors[v] = kMaterialLooks[vertexMaterial[v]].baseRgb;
	}
	std::vector<std::array<float, 2>> specular(n);
	for (size_t v = 0; v < n; ++v)
		specular[v] = {kMaterialLooks[vertexMaterial[v]].specular, kMaterialLooks[vertexMaterial[v]].shininess};
	std::vector<std::array<float, 3>> normals = mesh.normals;
	if (normals.empty())
		computeNormals(mesh.positions, mesh.triangles, normals);

	makeCurrent();
	GpuMesh g;
	g.vertexCount = n;
	g.closed = !mesh.materials.empty();
	gl_.glGenVertexArrays(1, &g.vao);
	gl_.glBindVertexArray(g.vao);
	auto upload = [&](GLuint &buf, const void *data, size_t bytes, GLuint attr, int comps, GLenum usage) {
		gl_.glGenBuffers(1, &buf);
		gl_.glBindBuffer(GL_ARRAY_BUFFER, buf);
		gl_.glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(bytes), data, usage);
		gl_.glEnableVertexAttribArray(attr);
		gl_.glVertexAttribPointer(attr, comps, GL_FLOAT, GL_FALSE, 0, nullptr);
	};
	upload(g.positions, mesh.positions.data(), n * 12, kPosition, 3, GL_DYNAMIC_DRAW);
	upload(g.normals, normals.data(), n * 12, kNormal, 3, GL_DYNAMIC_DRAW);
	upload(g.colors, colors.data(), n * 12, kColor, 3, GL_STATIC_DRAW);
	upload(g.specular, specular.data(), n * 8, kSpecular, 2, GL_STATIC_DRAW);
	/* The triangles in TriangleRun order (the skin first, which hides most of the rest early). */
	std::vector<std::array<uint32_t, 3>> ordered;
	ordered.reserve(mesh.triangles.size());
	for (size_t run = 0; run < kRuns; ++run) {
		g.runStart[run] = static_cast<GLsizei>(ordered.size() * 3);
		for (size_t t = 0; t < mesh.triangles.size(); ++t) {
			const uint8_t m = g.closed ? mesh.materials[t] : 0;
			const bool both = twoSided(m), shiny = glossy(m);
			const bool inRun = run == kOneSidedMatte ? !both && !shiny : run == kTwoSidedMatte ? both && !shiny
									  : run == kTwoSidedGlossy ? both && shiny
									  : !both && shiny;
			if (inRun)
				ordered.push_back(mesh.triangles[t]);
		}
	}
	g.runStart[kRuns] = static_cast<GLsizei>(ordered.size() * 3);
	gl_.glGenBuffers(1, &g.indices);
	gl_.glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.indices);
	gl_.glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(ordered.size() * 12), ordered.data(), GL_STATIC_DRAW);
	gl_.glBindVertexArray(0);
	if (GLenum e = gl_.glGetError(); e != GL_NO_ERROR) {
		log().error("renderer: GL error 0x{:x} uploading a mesh", e);
		return -EIO;
	}
	meshes_.push_back(g);
	return static_cast<int>(meshes_.size() - 1);
}

int OsmesaRenderer::updateVertices(int meshId, std::span<const std::array<float, 3>> positions,
				   std::span<const std::array<float, 3>> normals)
{
	if (meshId < 0 || static_cast<size_t>(meshId) >= meshes_.size())
		return -ENOENT;
	const GpuMesh &g = meshes_[meshId];
	if (positions.size() != g.vertexCount || (!normals.empty() && normals.size() != g.vertexCount))
		return -EINVAL;
	makeCurrent();
	gl_.glBindBuffer(GL_ARRAY_BUFFER, g.positions);
	gl_.glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(positions.size_bytes()), positions.data());
	if (!normals.empty()) {
		gl_.glBindBuffer(GL_ARRAY_BUFFER, g.normals);
		gl_.glBufferSubData(GL_ARRAY_BUFFER, 0, static_cast<GLsizeiptr>(normals.size_bytes()), normals.data());
	}
	return 0;
}

int OsmesaRenderer::setMorphTargets(int meshId, const MorphTargets &t)
{
	if (meshId < 0 || static_cast<size_t>(meshId) >= meshes_.size())
		return -ENOENT;
	GpuMesh &g = meshes_[meshId];
	const size_t entries = t.shape.size();
	if (t.shapeCount > static_cast<size_t>(kMaxMorphShapes) || t.vertexStart.size() != g.vertexCount + 1 ||
	    t.positionDeltas.size() != entries || t.normalDeltas.size() != entries || t.vertexStart.back() != entries) {
		log().error("renderer: morph targets inconsistent ({} shapes, max {}; {} entries; {} offsets for {} vertices)",
			    t.shapeCount, kMaxMorphShapes, entries, t.vertexStart.size(), g.vertexCount);
		return -EINVAL;
	}
	std::vector<std::array<uint32_t, 2>> range(g.vertexCount);
	for (size_t v = 0; v < g.vertexCount; ++v) {
		if (t.vertexStart[v + 1] < t.vertexStart[v])
			return -EINVAL;
		range[v] = {t.vertexStart[v], t.vertexStart[v + 1] - t.vertexStart[v]};
	}
	std::vector<std::array<float, 4>> texels(entries * 2);
	for (size_t e = 0; e < entries; ++e) {
		if (t.shape[e] >= t.shapeCount)
			return -EINVAL;
		const auto &d = t.positionDeltas[e], &nd = t.normalDeltas[e];
		texels[2 * e] = {d[0], d[1], d[2], static_cast<float>(t.shape[e])};
		texels[2 * e + 1] = {nd[0], nd[1], nd[2], 0.0f};
	}
	if (texels.empty())
		texels.push_back({0, 0, 0, 0}); /* a texture buffer needs storage */
	makeCurrent();
	gl_.glBindVertexArray(g.vao);
	if (!g.morphRange)
		gl_.glGenBuffers(1, &g.morphRange);
	gl_.glBindBuffer(GL_ARRAY_BUFFER, g.morphRange);
	gl_.glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(range.size() * 8), range.data(), GL_STATIC_DRAW);
	gl_.glEnableVertexAttribArray(kMorphRange);
	gl_.glVertexAttribIPointer(kMorphRange, 2, GL_UNSIGNED_INT, 0, nullptr);
	gl_.glBindVertexArray(0);
	if (!g.morphBuffer)
		gl_.glGenBuffers(1, &g.morphBuffer);
	gl_.glBindBuffer(GL_TEXTURE_BUFFER, g.morphBuffer);
	gl_.glBufferData(GL_TEXTURE_BUFFER, static_cast<GLsizeiptr>(texels.size() * 16), texels.data(), GL_STATIC_DRAW);
	if (!g.morphTexture)
		gl_.glGenTextures(1, &g.morphTexture);
	gl_.glBindTexture(GL_TEXTURE_BUFFER, g.morphTexture);
	gl_.glTexBuffer(GL_TEXTURE_BUFFER, GL_RGBA32F, g.morphBuffer);
	gl_.glBindTexture(GL_TEXTURE_BUFFER, 0);
	g.morphShapes = t.shapeCount;
	g.morphWeights.fill(0.0f);
	if (GLenum e = gl_.glGetError(); e != GL_NO_ERROR) {
		log().error("renderer: GL error 0x{:x} uploading morph targets", e);
		return -EIO;
	}
	return 0;
}

int OsmesaRenderer::setMorphWeights(int meshId, std::span<const float> weights)
{
	if (meshId < 0 || static_cast<size_t>(meshId) >= meshes_.size())
		return -ENOENT;
	GpuMesh &g = meshes_[meshId];
	if (!g.morphTexture || weights.size() != g.morphShapes)
		return -EINVAL;
	std::copy(weights.begin(), weights.end(), g.morphWeights.begin());
	return 0;
}

/*
 * Pinhole projection with pixel centres at integer coordinates (the OpenCV/Kinect convention):
 * u = cx + fx X / -Z. Rows are flipped so that GL row 0 is the image's top row, which makes
 * glReadPixels deliver top row first; mirror flips the columns.
 */
std::array<float, 16> projection(const CameraIntrinsics &c, bool mirror)
{
	const float w = static_cast<float>(c.width), h = static_cast<float>(c.height);
	const float n = c.nearM, f = c.farM;
	std::array<float, 16> p{}; /* column-major */
	const float sx = mirror ? -1.0f : 1.0f;
	p[0] = sx * 2.0f * c.fxPx / w;
	p[8] = sx * (1.0f - 2.0f * (c.cxPx + 0.5f) / w);
	p[5] = -2.0f * c.fyPx / h;
	p[9] = 1.0f - 2.0f * (c.cyPx + 0.5f) / h;
	p[10] = -(f + n) / (f - n);
	p[14] = -2.0f * f * n / (f - n);
	p[11] = -1.0f;
	return p;
}

/* The inverse transpose of the upper 3x3, so normals stay normal under non-uniform scale. */
std::array<float, 9> normalMatrix(const std::array<float, 16> &m)
{
	const float a = m[0], b = m[4], c = m[8], d = m[1], e = m[5], f = m[9], g = m[2], h = m[6], i = m[10];
	const float A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
	const float D = -(b * i - c * h), E = a * i - c * g, F = -(a * h - b * g);
	const float G = b * f - c * e, H = -(a * f - c * d), I = a * e - b * d;
	float det = a * A + b * B + c * C;
	if (std::fabs(det) < 1e-20f)
		det = 1.0f;
	/* The inverse transpose is the cofactor matrix / det; A, B, C are row 0 of it, so the columns are
	 * (A, D, G), (B, E, H), (C, F, I). Stored row by row it was the inverse, which turned the normals
	 * against the head (the two-sided flip then lit half a turned cheek from behind: a seam). */
	return {A / det, D / det, G / det, B / det, E / det, H / det, C / det, F / det, I / det};
}

int OsmesaRenderer::render(const RenderParams &params, std::span<const DrawItem> items, const RenderOutput &out)
{
	const CameraIntrinsics &cam = params.camera;
	if (cam.width <= 0 || cam.height <= 0 || cam.width > maxWidth_ || cam.height > maxHeight_ ||
	    !(cam.nearM > 0) || !(cam.farM > cam.nearM))
		return -EINVAL;
	const size_t pixels = static_cast<size_t>(cam.width) * cam.height;
	if (out.rgba.size() < pixels * 4 || (!out.depthM.empty() && out.depthM.size() < pixels))
		return -EINVAL;
	for (const DrawItem &it : items)
		if (it.meshId < 0 || static_cast<size_t>(it.meshId) >= meshes_.size())
			return -ENOENT;
	const auto &kd = params.keyLightDir;
	const float kn = std::sqrt(kd[0] * kd[0] + kd[1] * kd[1] + kd[2] * kd[2]);
	if (!(kn > 0))
		return -EINVAL;
	const std::array<float, 3> keyLight{kd[0] / kn, kd[1] / kn, kd[2] / kn};

	/*
	 * Colour only: draw straight into the caller's buffer, bound as OSMesa's default framebuffer
	 * (the flush at glFinish is the one copy; no FBO, no glReadPixels). OSMesa's default y-up rows
	 * put GL row 0 first in memory, which the flipped projection makes the image's top row.
	 * With metric depth, or with split draws (whose flushes must not copy out a partial frame): the
	 * FBO, read back.
	 */
	const bool wantDepth = !out.depthM.empty();
	const bool direct = !wantDepth && directOutput_ && drawSplits_ == 0;
	if (direct) {
		if (!OSMesaMakeCurrent(context_, out.rgba.data(), GL_UNSIGNED_BYTE, cam.width, cam.height)) {
			log().error("renderer: OSMesaMakeCurrent on the output buffer failed");
			return -EIO;
		}
		gl_.glBindFramebuffer(GL_FRAMEBUFFER, 0);
	} else {
		makeCurrent();
		gl_.glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
		/* The metric-depth attachment costs fill rate: draw into it only when depth is asked for. */
		const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, static_cast<GLenum>(wantDepth ? GL_COLOR_ATTACHMENT1 : GL_NONE)};
		gl_.glDrawBuffers(2, bufs);
	}
	gl_.glViewport(0, 0, cam.width, cam.height);
	const float bg[4] = {params.backgroundRgb[0], params.backgroundRgb[1], params.backgroundRgb[2], 1.0f};
	const float zero[4] = {0, 0, 0, 0};
	const float one = 1.0f;
	gl_.glClearBufferfv(GL_COLOR, 0, bg);
	if (wantDepth)
		gl_.glClearBufferfv(GL_COLOR, 1, zero);
	gl_.glClearBufferfv(GL_DEPTH, 0, &one);

	const std::array<float, 16> proj = projection(cam, params.mirror);
	const unsigned depthBit = wantDepth ? kDepthBit : 0;
	/* Split draws: the frame's indices in drawSplits_ parts of whole triangles, flushed one by one
	 * (without splits one part that never fills: one draw per run, no flush). */
	GLsizei splitIndices = std::numeric_limits<GLsizei>::max(), sinceFlush = 0;
	if (drawSplits_ > 0) {
		GLsizei totalIndices = 0;
		for (const DrawItem &it : items)
			totalIndices += meshes_[it.meshId].runStart[kRuns];
		splitIndices = std::max<GLsizei>((totalIndices / 3 + drawSplits_ - 1) / drawSplits_ * 3, 3);
	}
	for (const DrawItem &it : items) {
		const GpuMesh &g = meshes_[it.meshId];
		const std::array<float, 9> nm = normalMatrix(it.modelToCamera);
		/* Counter-clockwise outside in model space; the row flip of the projection reverses the
		 * winding on screen, and mirror or a reflecting transform reverse it again. */
		const float det = nm[0] * (nm[4] * nm[8] - nm[5] * nm[7]) - nm[3] * (nm[1] * nm[8] - nm[2] * nm[7]) +
				  nm[6] * (nm[1] * nm[5] - nm[2] * nm[4]);
		gl_.glFrontFace(params.mirror != (det < 0) ? GL_CCW : GL_CW);
		gl_.glBindVertexArray(g.vao);
		const bool cull = cullBackFaces_ && g.closed;
		for (size_t run = 0; run < kRuns; ++run) {
			const GLsizei first = g.runStart[run], count = g.runStart[run + 1] - first;
			if (count == 0)
				continue;
			const bool shiny = run == kTwoSidedGlossy || run == kOneSidedGlossy;
			const Program &p = programs_[(g.morphTexture ? kMorphBit : 0) | (shiny ? kGlossyBit : 0) | depthBit];
			gl_.glUseProgram(p.id);
			gl_.glUniformMatrix4fv(p.uProjection, 1, GL_FALSE, proj.data());
			gl_.glUniform1f(p.uLightIntensity, params.lightIntensity);
			gl_.glUniform3fv(p.uKeyLight, 1, keyLight.data());
			gl_.glUniform3fv(p.uLightWeights, 1, params.lightWeights.data());
			gl_.glUniformMatrix4fv(p.uModelToCamera, 1, GL_FALSE, it.modelToCamera.data());
			gl_.glUniformMatrix3fv(p.uNormalToCamera, 1, GL_FALSE, nm.data());
			if (g.morphTexture) {
				gl_.glActiveTexture(GL_TEXTURE0);
				gl_.glBindTexture(GL_TEXTURE_BUFFER, g.morphTexture);
				gl_.glUniform1fv(p.uMorphWeights, kMaxMorphShapes, g.morphWeights.data());
			}
			if (cull && (run == kOneSidedMatte || run == kOneSidedGlossy))
				gl_.glEnable(GL_CULL_FACE);
			else
				gl_.glDisable(GL_CULL_FACE);
			/* Each part goes to the rasteriser threads while the next is shaded and binned; the
			 * last is flushed by the read-back. */
			for (GLsizei done = 0; done < count;) {
				const GLsizei n = std::min(splitIndices - sinceFlush, count - done);
				gl_.glDrawElements(GL_TRIANGLES, n, GL_UNSIGNED_INT,
						   reinterpret_cast<const void *>(static_cast<size_t>(first + done) * sizeof(uint32_t)));
				done += n;
				sinceFlush += n;
				if (sinceFlush == splitIndices) {
					gl_.glFlush();
					sinceFlush = 0;
				}
			}
		}
		gl_.glDisable(GL_CULL_FACE);
	}
	gl_.glBindVertexArray(0);

	if (direct) {
		/* Waits for llvmpipe's threads and copies the frame into out.rgba; nothing is left to
		 * flush into that buffer later (OSMesa copies only what was drawn since the last flush). */
		gl_.glFinish();
	} else {
		gl_.glReadBuffer(GL_COLOR_ATTACHMENT0);
		gl_.glReadPixels(0, 0, cam.width, cam.height, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
		if (wantDepth) {
			gl_.glReadBuffer(GL_COLOR_ATTACHMENT1);
			gl_.glReadPixels(0, 0, cam.width, cam.height, GL_RED, GL_FLOAT, out.depthM.data());
		}
	}
	if (GLenum e = gl_.glGetError(); e != GL_NO_ERROR) {
		log().error("renderer: GL error 0x{:x} while rendering", e);
		return -EIO;
	}
	return 0;
}

} /* namespace */

std::unique_ptr<Renderer> createRenderer(int maxWidth, int maxHeight)
{
	return OsmesaRenderer::create(maxWidth, maxHeight, RendererOptions{});
}

std::unique_ptr<Renderer> createRenderer(int maxWidth, int maxHeight, const RendererOptions &options)
{
	return OsmesaRenderer::create(maxWidth, maxHeight, options);
}

} /* namespace facekiosk::pipeline */
