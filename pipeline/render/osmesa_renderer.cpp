/*
 * The OSMesa backend of pipeline::Renderer: GL 3.3 core on llvmpipe, drawing into a framebuffer object
 * (colour RGBA8 + linear depth R32F + a depth buffer) that glReadPixels copies out. This is the only
 * file of the project that includes GL/osmesa.h (the layering test checks it).
 */
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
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
	X(glDrawElements) X(glEnable) X(glEnableVertexAttribArray) X(glFinish) X(glFramebufferRenderbuffer) \
	X(glGenBuffers) X(glGenFramebuffers) X(glGenRenderbuffers) X(glGenVertexArrays) X(glGetError) \
	X(glGetProgramInfoLog) X(glGetProgramiv) X(glGetShaderInfoLog) X(glGetShaderiv) X(glGetString) \
	X(glGetUniformLocation) X(glLinkProgram) X(glPixelStorei) X(glReadBuffer) X(glReadPixels) \
	X(glRenderbufferStorage) X(glShaderSource) X(glUniform1f) X(glUniformMatrix3fv) \
	X(glUniformMatrix4fv) X(glUseProgram) X(glVertexAttribPointer) X(glViewport) X(glBindAttribLocation) \
	X(glBindFragDataLocation)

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

constexpr const char *kVertexShader = R"(#version 330 core
in vec3 aPosition;
in vec3 aNormal;
in vec3 aColor;
in vec2 aSpecular;
uniform mat4 uModelToCamera;
uniform mat3 uNormalToCamera;
uniform mat4 uProjection;
out vec3 vPosCam;
out vec3 vNormalCam;
out vec3 vColor;
out vec2 vSpecular;
void main()
{
	vec4 p = uModelToCamera * vec4(aPosition, 1.0);
	vPosCam = p.xyz;
	vNormalCam = uNormalToCamera * aNormal;
	vColor = aColor;
	vSpecular = aSpecular;
	gl_Position = uProjection * p;
}
)";

/*
 * A key light from the upper left, a fill from the right and a soft rim from behind-above; linear
 * colours are lit, then encoded to sRGB. The second output is the metric depth along the optical axis.
 */
constexpr const char *kFragmentShader = R"(#version 330 core
in vec3 vPosCam;
in vec3 vNormalCam;
in vec3 vColor;
in vec2 vSpecular;
uniform float uLightIntensity;
out vec4 fragColor;
out float fragDepthM;
void main()
{
	vec3 n = normalize(vNormalCam);
	vec3 v = normalize(-vPosCam);
	if (dot(n, v) < 0.0)
		n = -n; /* two-sided: inner surfaces (mouth interior) are lit from the viewer's side */
	const vec3 kKey = normalize(vec3(-0.45, 0.55, 0.75));
	const vec3 kFill = normalize(vec3(0.7, 0.05, 0.55));
	const vec3 kRim = normalize(vec3(0.1, 0.6, -0.8));
	float key = max(dot(n, kKey), 0.0);
	float fill = max(dot(n, kFill), 0.0);
	float rim = pow(1.0 - max(dot(n, v), 0.0), 3.0) * 0.25;
	float diffuse = 0.22 + 0.78 * key + 0.30 * fill + rim + 0.15 * max(dot(n, kRim), 0.0);
	vec3 h = normalize(kKey + v);
	float spec = vSpecular.x * pow(max(dot(n, h), 0.0), vSpecular.y) * step(0.0, dot(n, kKey));
	vec3 c = uLightIntensity * (vColor * diffuse + vec3(spec));
	fragColor = vec4(pow(clamp(c, 0.0, 1.0), vec3(1.0 / 2.2)), 1.0);
	fragDepthM = -vPosCam.z;
}
)";

enum Attribute : GLuint { kPosition = 0, kNormal = 1, kColor = 2, kSpecular = 3 };

struct GpuMesh {
	GLuint vao = 0;
	GLuint positions = 0;
	GLuint normals = 0;
	GLuint colors = 0;
	GLuint specular = 0;
	GLuint indices = 0;
	GLsizei indexCount = 0;
	size_t vertexCount = 0;
};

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
	static std::unique_ptr<OsmesaRenderer> create(int maxWidth, int maxHeight);
	~OsmesaRenderer() override;

	int addMesh(const Mesh &mesh) override;
	int updateVertices(int meshId, std::span<const std::array<float, 3>> positions,
			   std::span<const std::array<float, 3>> normals) override;
	int render(const RenderParams &params, std::span<const DrawItem> items, const RenderOutput &out) override;

private:
	OsmesaRenderer() = default;
	int init(int maxWidth, int maxHeight);
	GLuint compile(GLenum type, const char *source);
	void makeCurrent();

	OSMesaContext context_ = nullptr;
	std::vector<uint8_t> dummyBuffer_; /* OSMesa wants a bound buffer; we draw into the FBO */
	Gl gl_;
	GLuint program_ = 0;
	GLuint fbo_ = 0;
	GLuint colorRb_ = 0;
	GLuint depthMRb_ = 0;
	GLuint depthRb_ = 0;
	GLint uModelToCamera_ = -1;
	GLint uNormalToCamera_ = -1;
	GLint uProjection_ = -1;
	GLint uLightIntensity_ = -1;
	int maxWidth_ = 0;
	int maxHeight_ = 0;
	std::vector<GpuMesh> meshes_;
	std::vector<std::array<float, 3>> normalScratch_;
};

std::unique_ptr<OsmesaRenderer> OsmesaRenderer::create(int maxWidth, int maxHeight)
{
	std::unique_ptr<OsmesaRenderer> r(new OsmesaRenderer());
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

GLuint OsmesaRenderer::compile(GLenum type, const char *source)
{
	GLuint s = gl_.glCreateShader(type);
	gl_.glShaderSource(s, 1, &source, nullptr);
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

	GLuint vs = compile(GL_VERTEX_SHADER, kVertexShader);
	GLuint fs = compile(GL_FRAGMENT_SHADER, kFragmentShader);
	if (!vs || !fs)
		return -EINVAL;
	program_ = gl_.glCreateProgram();
	gl_.glAttachShader(program_, vs);
	gl_.glAttachShader(program_, fs);
	gl_.glBindAttribLocation(program_, kPosition, "aPosition");
	gl_.glBindAttribLocation(program_, kNormal, "aNormal");
	gl_.glBindAttribLocation(program_, kColor, "aColor");
	gl_.glBindAttribLocation(program_, kSpecular, "aSpecular");
	gl_.glBindFragDataLocation(program_, 0, "fragColor");
	gl_.glBindFragDataLocation(program_, 1, "fragDepthM");
	gl_.glLinkProgram(program_);
	gl_.glDeleteShader(vs);
	gl_.glDeleteShader(fs);
	GLint ok = 0;
	gl_.glGetProgramiv(program_, GL_LINK_STATUS, &ok);
	if (!ok) {
		char info[1024] = {};
		gl_.glGetProgramInfoLog(program_, sizeof(info), nullptr, info);
		log().error("renderer: shader program does not link: {}", info);
		return -EINVAL;
	}
	uModelToCamera_ = gl_.glGetUniformLocation(program_, "uModelToCamera");
	uNormalToCamera_ = gl_.glGetUniformLocation(program_, "uNormalToCamera");
	uProjection_ = gl_.glGetUniformLocation(program_, "uProjection");
	uLightIntensity_ = gl_.glGetUniformLocation(program_, "uLightIntensity");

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
			GLuint b[5] = {m.positions, m.normals, m.colors, m.specular, m.indices};
			gl_.glDeleteBuffers(5, b);
			gl_.glDeleteVertexArrays(1, &m.vao);
		}
		GLuint rbs[3] = {colorRb_, depthMRb_, depthRb_};
		gl_.glDeleteRenderbuffers(3, rbs);
		gl_.glDeleteFramebuffers(1, &fbo_);
		gl_.glDeleteProgram(program_);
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
	g.indexCount = static_cast<GLsizei>(mesh.triangles.size() * 3);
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
	gl_.glGenBuffers(1, &g.indices);
	gl_.glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.indices);
	gl_.glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(mesh.triangles.size() * 12),
			 mesh.triangles.data(), GL_STATIC_DRAW);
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
	/* inverse = adj / det with adj = cofactor^T; inverse transpose = cofactor / det (column-major). */
	return {A / det, B / det, C / det, D / det, E / det, F / det, G / det, H / det, I / det};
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

	makeCurrent();
	gl_.glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
	gl_.glViewport(0, 0, cam.width, cam.height);
	const float bg[4] = {params.backgroundRgb[0], params.backgroundRgb[1], params.backgroundRgb[2], 1.0f};
	const float zero[4] = {0, 0, 0, 0};
	const float one = 1.0f;
	/* The metric-depth attachment costs fill rate: draw into it only when depth is asked for. */
	const bool wantDepth = !out.depthM.empty();
	const GLenum bufs[2] = {GL_COLOR_ATTACHMENT0, static_cast<GLenum>(wantDepth ? GL_COLOR_ATTACHMENT1 : GL_NONE)};
	gl_.glDrawBuffers(2, bufs);
	gl_.glClearBufferfv(GL_COLOR, 0, bg);
	if (wantDepth)
		gl_.glClearBufferfv(GL_COLOR, 1, zero);
	gl_.glClearBufferfv(GL_DEPTH, 0, &one);

	gl_.glUseProgram(program_);
	const std::array<float, 16> proj = projection(cam, params.mirror);
	gl_.glUniformMatrix4fv(uProjection_, 1, GL_FALSE, proj.data());
	gl_.glUniform1f(uLightIntensity_, params.lightIntensity);
	for (const DrawItem &it : items) {
		const GpuMesh &g = meshes_[it.meshId];
		const std::array<float, 9> nm = normalMatrix(it.modelToCamera);
		gl_.glUniformMatrix4fv(uModelToCamera_, 1, GL_FALSE, it.modelToCamera.data());
		gl_.glUniformMatrix3fv(uNormalToCamera_, 1, GL_FALSE, nm.data());
		gl_.glBindVertexArray(g.vao);
		gl_.glDrawElements(GL_TRIANGLES, g.indexCount, GL_UNSIGNED_INT, nullptr);
	}
	gl_.glBindVertexArray(0);

	gl_.glReadBuffer(GL_COLOR_ATTACHMENT0);
	gl_.glReadPixels(0, 0, cam.width, cam.height, GL_RGBA, GL_UNSIGNED_BYTE, out.rgba.data());
	if (!out.depthM.empty()) {
		gl_.glReadBuffer(GL_COLOR_ATTACHMENT1);
		gl_.glReadPixels(0, 0, cam.width, cam.height, GL_RED, GL_FLOAT, out.depthM.data());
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
	return OsmesaRenderer::create(maxWidth, maxHeight);
}

} /* namespace facekiosk::pipeline */
