/*
 * AOI-constrained Laplacian deformation (ALGORITHM.md §7, the paper's process 1) and the plain
 * least-squares Laplacian baseline, sharing one sparse factorisation.
 */
#include "pipeline/avatar/blendshape_generator.h"

#include <algorithm>
#include <cerrno>
#include <atomic>
#include <cmath>
#include <functional>
#include <numeric>
#include <thread>
#include <unordered_map>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "pipeline/log.h"

namespace facekiosk::pipeline {

using SparseMatrix = Eigen::SparseMatrix<double>;
using Matrix = Eigen::Matrix<double, Eigen::Dynamic, 3>;

struct Scratch {
	Matrix rhs, v, vPrev, l, lp, rhsFree, vFree, target;
	std::vector<double> xyz; /* interleaved working vector of the fused solve */
	size_t solves = 0;
	std::vector<std::array<double, 3>> d, dNext;
	std::vector<uint8_t> inActive;
	std::vector<uint32_t> active;
};

struct BlendshapeGenerator::Impl {
	GeneratorOptions options;
	size_t n = 0;
	std::vector<uint32_t> controls;
	SparseMatrix laplacian;  /* M: (M V)_v = sum_i w_i (v_i - v) */
	SparseMatrix laplacianT;
	Eigen::SimplicialLDLT<SparseMatrix> solver;
	/* The factor P A P^T = L D L^T, flattened for the fused three-column solve. */
	std::vector<int> perm;
	std::vector<int> lStart, lRow;
	std::vector<double> lValue, dInv;
	Matrix v0;               /* neutral positions */
	Matrix l0;               /* M V0 */
	Eigen::VectorXd l0Norm;
	double regulariser = 0;
	/* Adjacency (CSR) with edge lengths, for the displacement propagation of eq. 12. */
	std::vector<uint32_t> adjStart, adj;
	std::vector<double> adjInvLen;
	std::vector<bool> isControl;
	/* Hard constraints: the free vertices' system. */
	std::vector<int> freeIndex;
	std::vector<uint32_t> freeVertices;
	SparseMatrix freeToControl; /* M_FC, columns indexed by full vertex index */
	Scratch scratch;             /* for generate() */

	/* Per-thread working memory of one shape. */
	Scratch makeScratch() const
	{
		Scratch w;
		w.rhs.resize(n, 3);
		w.v.resize(n, 3);
		w.vPrev.resize(n, 3);
		w.xyz.resize(3 * std::max(n, freeVertices.size()));
		w.l.resize(n, 3);
		w.lp.resize(n, 3);
		w.d.resize(n);
		w.dNext.resize(n);
		w.inActive.assign(n, 0);
		w.rhsFree.resize(freeVertices.size(), 3);
		w.vFree.resize(freeVertices.size(), 3);
		w.target.resize(n, 3);
		return w;
	}
	int run(Scratch &w, std::span<const std::array<float, 3>> controlDisplacementM,
		std::vector<std::array<float, 3>> &deltasM, std::vector<float> *factors) const;
	void flattenFactor();
	void solve(const Matrix &b, Matrix &x, std::vector<double> &xyz) const;
};

/*
 * Eigen's solve() runs the two triangular solves once per right-hand-side column, reading the
 * factor six times for an x, y, z solve; this reads it twice, the three columns interleaved.
 */
void BlendshapeGenerator::Impl::flattenFactor()
{
	const SparseMatrix &l = solver.matrixL().nestedExpression(); /* strictly lower, unit diagonal implied */
	const size_t rows = static_cast<size_t>(l.rows());
	perm.assign(rows, 0);
	const auto &p = solver.permutationP().indices();
	for (size_t i = 0; i < rows; ++i) {
		perm[i] = p.size() ? p[static_cast<Eigen::Index>(i)] : static_cast<int>(i);
	}
	lStart.assign(rows + 1, 0);
	lRow.clear();
	lValue.clear();
	lRow.reserve(l.nonZeros());
	lValue.reserve(l.nonZeros());
	for (Eigen::Index col = 0; col < l.outerSize(); ++col) {
		for (SparseMatrix::InnerIterator it(l, col); it; ++it) {
			lRow.push_back(static_cast<int>(it.row()));
			lValue.push_back(it.value());
		}
		lStart[col + 1] = static_cast<int>(lRow.size());
	}
	const Eigen::VectorXd d = solver.vectorD();
	dInv.resize(rows);
	for (size_t i = 0; i < rows; ++i)
		dInv[i] = 1.0 / d[static_cast<Eigen::Index>(i)];
}

void BlendshapeGenerator::Impl::solve(const Matrix &b, Matrix &x, std::vector<double> &xyz) const
{
	const size_t rows = perm.size();
	double *y = xyz.data();
	for (size_t i = 0; i < rows; ++i)
		for (int k = 0; k < 3; ++k)
			y[3 * perm[i] + k] = b(static_cast<Eigen::Index>(i), k);
	for (size_t j = 0; j < rows; ++j) { /* L y' = y */
		const double y0 = y[3 * j], y1 = y[3 * j + 1], y2 = y[3 * j + 2];
		for (int e = lStart[j]; e < lStart[j + 1]; ++e) {
			double *t = y + 3 * lRow[e];
			const double v = lValue[e];
			t[0] -= v * y0;
			t[1] -= v * y1;
			t[2] -= v * y2;
		}
	}
	for (size_t j = 0; j < rows; ++j)
		for (int k = 0; k < 3; ++k)
			y[3 * j + k] *= dInv[j];
	for (size_t j = rows; j-- > 0;) { /* L^T y'' = y' */
		double a0 = y[3 * j], a1 = y[3 * j + 1], a2 = y[3 * j + 2];
		for (int e = lStart[j]; e < lStart[j + 1]; ++e) {
			const double *t = y + 3 * lRow[e];
			const double v = lValue[e];
			a0 -= v * t[0];
			a1 -= v * t[1];
			a2 -= v * t[2];
		}
		y[3 * j] = a0;
		y[3 * j + 1] = a1;
		y[3 * j + 2] = a2;
	}
	x.resize(static_cast<Eigen::Index>(rows), 3);
	for (size_t i = 0; i < rows; ++i)
		for (int k = 0; k < 3; ++k)
			x(static_cast<Eigen::Index>(i), k) = y[3 * perm[i] + k];
}

namespace {

uint64_t edgeKey(uint32_t a, uint32_t b)
{
	return a < b ? (static_cast<uint64_t>(a) << 32) | b : (static_cast<uint64_t>(b) << 32) | a;
}

} /* namespace */

std::string checkManifold(const Mesh &mesh)
{
	const size_t n = mesh.positions.size();
	if (n == 0 || mesh.triangles.empty())
		return "the mesh has no vertices or no triangles";
	std::unordered_map<uint64_t, int> edges;
	edges.reserve(mesh.triangles.size() * 2);
	for (size_t t = 0; t < mesh.triangles.size(); ++t) {
		const auto &tr = mesh.triangles[t];
		for (uint32_t i : tr)
			if (i >= n)
				return "triangle " + std::to_string(t) + " uses vertex " + std::to_string(i) + " but the mesh has " +
				       std::to_string(n) + " vertices";
		if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2])
			return "triangle " + std::to_string(t) + " repeats a vertex";
		for (int k = 0; k < 3; ++k) {
			int &count = edges[edgeKey(tr[k], tr[(k + 1) % 3])];
			if (++count > 2)
				return "not a manifold: edge " + std::to_string(std::min(tr[k], tr[(k + 1) % 3])) + "-" +
				       std::to_string(std::max(tr[k], tr[(k + 1) % 3])) + " is shared by more than two triangles";
		}
	}
	for (const auto &p : mesh.positions)
		for (float c : p)
			if (!std::isfinite(c))
				return "a vertex position is not finite";
	return {};
}

BlendshapeGenerator::~BlendshapeGenerator() = default;

std::unique_ptr<BlendshapeGenerator> BlendshapeGenerator::create(const Mesh &neutral, std::span<const uint32_t> controls,
								  const GeneratorOptions &options, std::string *error)
{
	auto fail = [error](const std::string &msg) -> std::unique_ptr<BlendshapeGenerator> {
		if (error)
			*error = msg;
		return nullptr;
	};
	if (std::string problem = checkManifold(neutral); !problem.empty())
		return fail(problem);
	const size_t n = neutral.positions.size();
	if (controls.empty())
		return fail("no control points");
	for (size_t i = 0; i < controls.size(); ++i)
		if (controls[i] >= n)
			return fail("control point " + std::to_string(i) + " is vertex " + std::to_string(controls[i]) +
				    ", out of range (the mesh has " + std::to_string(n) + " vertices)");

	std::unique_ptr<BlendshapeGenerator> g(new BlendshapeGenerator());
	g->impl_ = std::make_unique<Impl>();
	Impl &m = *g->impl_;
	m.options = options;
	m.n = n;
	m.controls.assign(controls.begin(), controls.end());
	m.v0.resize(n, 3);
	for (size_t i = 0; i < n; ++i)
		for (int k = 0; k < 3; ++k)
			m.v0(i, k) = neutral.positions[i][k];

	/* Cotangent weights (eq. 10, 11): w_ij = (cot alpha + cot beta) / 2, clamped against slivers. */
	std::unordered_map<uint64_t, double> w;
	w.reserve(neutral.triangles.size() * 2);
	for (const auto &t : neutral.triangles) {
		for (int k = 0; k < 3; ++k) {
			uint32_t a = t[k], b = t[(k + 1) % 3], c = t[(k + 2) % 3];
			Eigen::Vector3d ea = m.v0.row(a) - m.v0.row(c), eb = m.v0.row(b) - m.v0.row(c);
			double cr = ea.cross(eb).norm();
			double cot = cr > 1e-18 ? ea.dot(eb) / cr : 0.0;
			w[edgeKey(a, b)] += 0.5 * std::clamp(cot, -5.0, 50.0);
		}
	}
	std::vector<Eigen::Triplet<double>> trip;
	trip.reserve(w.size() * 4);
	std::vector<double> diag(n, 0.0);
	std::vector<std::vector<std::pair<uint32_t, double>>> nbr(n);
	for (const auto &[key, wij] : w) {
		uint32_t a = static_cast<uint32_t>(key >> 32), b = static_cast<uint32_t>(key & 0xffffffffu);
		trip.emplace_back(a, b, wij);
		trip.emplace_back(b, a, wij);
		diag[a] -= wij;
		diag[b] -= wij;
		double len = (m.v0.row(a) - m.v0.row(b)).norm();
		nbr[a].push_back({b, len});
		nbr[b].push_back({a, len});
	}
	for (size_t i = 0; i < n; ++i)
		trip.emplace_back(i, i, diag[i]);
	m.laplacian.resize(n, n);
	m.laplacian.setFromTriplets(trip.begin(), trip.end());
	m.laplacianT = m.laplacian.transpose();

	/* Connected components: those without a control point are only held by the regulariser. */
	const std::vector<uint32_t> root = componentRoots(neutral);
	std::vector<bool> rootControlled(n, false);
	for (uint32_t c : m.controls)
		rootControlled[root[c]] = true;
	g->controlled_.resize(n);
	for (size_t i = 0; i < n; ++i)
		g->controlled_[i] = rootControlled[root[i]];

	m.isControl.assign(n, false);
	for (uint32_t cidx : m.controls)
		m.isControl[cidx] = true;
	m.freeIndex.assign(n, -1);
	for (size_t i = 0; i < n; ++i)
		if (!m.isControl[i]) {
			m.freeIndex[i] = static_cast<int>(m.freeVertices.size());
			m.freeVertices.push_back(static_cast<uint32_t>(i));
		}
	double meanDiag = 0;
	for (size_t i = 0; i < n; ++i)
		meanDiag += std::fabs(diag[i]);
	meanDiag /= static_cast<double>(n);
	if (options.softConstraints) {
		/* Normal equations of min |M V - L|^2 + c^2 |V_ctrl - T|^2 + eps |V - V0|^2. */
		const double c2 = options.constraintWeight * options.constraintWeight;
		SparseMatrix a = m.laplacianT * m.laplacian;
		m.regulariser = 1e-9 * std::max(meanDiag * meanDiag, 1e-12);
		std::vector<Eigen::Triplet<double>> extra;
		for (size_t i = 0; i < n; ++i)
			extra.emplace_back(i, i, m.regulariser);
		for (uint32_t cidx : m.controls)
			extra.emplace_back(cidx, cidx, c2);
		SparseMatrix e(n, n);
		e.setFromTriplets(extra.begin(), extra.end());
		a += e;
		m.solver.compute(a);
	} else {
		/* Hard constraints: the free rows of M V = L with the control positions moved to the right:
		 * -M_FF V_F = -(L_F - M_FC T) (+ eps V0_F, which holds components without control points). */
		m.regulariser = 1e-9 * std::max(meanDiag, 1e-12);
		std::vector<Eigen::Triplet<double>> kt, ct;
		for (int col = 0; col < m.laplacian.outerSize(); ++col)
			for (SparseMatrix::InnerIterator it(m.laplacian, col); it; ++it) {
				int fi = m.freeIndex[it.row()];
				if (fi < 0)
					continue;
				int fj = m.freeIndex[it.col()];
				if (fj >= 0)
					kt.emplace_back(fi, fj, -it.value());
				else
					ct.emplace_back(fi, it.col(), it.value());
			}
		const size_t nf = m.freeVertices.size();
		for (size_t i = 0; i < nf; ++i)
			kt.emplace_back(i, i, m.regulariser);
		SparseMatrix k(nf, nf);
		k.setFromTriplets(kt.begin(), kt.end());
		m.freeToControl.resize(nf, n);
		m.freeToControl.setFromTriplets(ct.begin(), ct.end());
		m.solver.compute(k);
	}
	if (m.solver.info() != Eigen::Success)
		return fail("the Laplacian system cannot be factorised (degenerate mesh)");
	m.flattenFactor();

	m.l0 = m.laplacian * m.v0;
	m.l0Norm = m.l0.rowwise().norm();
	m.adjStart.assign(n + 1, 0);
	for (size_t i = 0; i < n; ++i) {
		m.adjStart[i + 1] = m.adjStart[i] + static_cast<uint32_t>(nbr[i].size());
		for (const auto &[j, len] : nbr[i]) {
			m.adj.push_back(j);
			m.adjInvLen.push_back(1.0 / std::max(len, 1e-12));
		}
	}
	m.scratch = m.makeScratch();
	return g;
}

int BlendshapeGenerator::generate(std::span<const std::array<float, 3>> controlDisplacementM,
				  std::vector<std::array<float, 3>> &deltasM)
{
	impl_->scratch.solves = 0;
	int ret = impl_->run(impl_->scratch, controlDisplacementM, deltasM, &lastFactors_);
	solves_ += impl_->scratch.solves;
	return ret;
}

int BlendshapeGenerator::generateBatch(std::span<const std::array<std::array<float, 3>, 68>> controls,
				       std::vector<std::vector<std::array<float, 3>>> &deltasM, int threads)
{
	deltasM.resize(controls.size());
	threads = std::clamp(threads, 1, 8);
	std::atomic<size_t> next{0};
	std::atomic<int> status{0};
	auto worker = [&](Scratch &w) {
		for (size_t i = next++; i < controls.size(); i = next++)
			if (int r = impl_->run(w, controls[i], deltasM[i], nullptr); r < 0)
				status = r;
	};
	std::vector<Scratch> scratch;
	for (int t = 1; t < threads; ++t)
		scratch.push_back(impl_->makeScratch());
	std::vector<std::thread> pool;
	for (int t = 1; t < threads; ++t)
		pool.emplace_back(worker, std::ref(scratch[t - 1]));
	impl_->scratch.solves = 0;
	worker(impl_->scratch);
	for (std::thread &t : pool)
		t.join();
	solves_ += impl_->scratch.solves;
	for (const Scratch &w : scratch)
		solves_ += w.solves;
	return status;
}

int BlendshapeGenerator::Impl::run(Scratch &w, std::span<const std::array<float, 3>> controlDisplacementM,
				   std::vector<std::array<float, 3>> &deltasM, std::vector<float> *factors) const
{
	const Impl &m = *this;
	if (controlDisplacementM.size() != m.controls.size())
		return -EINVAL;
	Matrix base;
	std::function<void(const Matrix &)> solve;
	if (m.options.softConstraints) {
		/* Constraint part of the right-hand side: c^2 T for the control rows, eps V0 everywhere. */
		const double c2 = m.options.constraintWeight * m.options.constraintWeight;
		base = m.regulariser * m.v0;
		for (size_t i = 0; i < m.controls.size(); ++i)
			for (int k = 0; k < 3; ++k)
				base(m.controls[i], k) += c2 * (m.v0(m.controls[i], k) + controlDisplacementM[i][k]);
		solve = [&m, &w, &base](const Matrix &lap) {
			w.rhs = m.laplacianT * lap + base;
			m.solve(w.rhs, w.v, w.xyz);
		};
	} else {
		w.target.setZero();
		for (size_t i = 0; i < m.controls.size(); ++i)
			for (int k = 0; k < 3; ++k)
				w.target(m.controls[i], k) = m.v0(m.controls[i], k) + controlDisplacementM[i][k];
		base = m.freeToControl * w.target;
		for (size_t f = 0; f < m.freeVertices.size(); ++f)
			base.row(f) += m.regulariser * m.v0.row(m.freeVertices[f]);
		solve = [&m, &w, &base](const Matrix &lap) {
			for (size_t f = 0; f < m.freeVertices.size(); ++f)
				w.rhsFree.row(f) = base.row(f) - lap.row(m.freeVertices[f]);
			m.solve(w.rhsFree, w.vFree, w.xyz);
			w.v = w.target;
			for (size_t f = 0; f < m.freeVertices.size(); ++f)
				w.v.row(m.freeVertices[f]) = w.vFree.row(f);
		};
	}
	solve(m.l0); /* the plain Laplacian result, and the AOI method's first step */
	++w.solves;

	if (factors)
		factors->clear();
	if (m.options.method == DeformMethod::Aoi) {
		/* Eq. 12: spread the control displacements over the mesh, control neighbours weighing more. */
		double maxD = 0;
		std::fill(w.d.begin(), w.d.end(), std::array<double, 3>{0, 0, 0});
		for (size_t i = 0; i < m.controls.size(); ++i) {
			for (int k = 0; k < 3; ++k)
				w.d[m.controls[i]][k] = controlDisplacementM[i][k];
			maxD = std::max(maxD, static_cast<double>(std::hypot(controlDisplacementM[i][0], controlDisplacementM[i][1], controlDisplacementM[i][2])));
		}
		/* Sweep only the vertices the displacements have reached so far (one ring per sweep). */
		std::fill(w.inActive.begin(), w.inActive.end(), 0);
		w.active.clear();
		auto activateAround = [&m, &w](uint32_t vtx) {
			for (uint32_t e = m.adjStart[vtx]; e < m.adjStart[vtx + 1]; ++e) {
				uint32_t j = m.adj[e];
				if (!m.isControl[j] && !w.inActive[j]) {
					w.inActive[j] = 1;
					w.active.push_back(j);
				}
			}
		};
		for (size_t i = 0; i < m.controls.size(); ++i)
			if (controlDisplacementM[i][0] != 0 || controlDisplacementM[i][1] != 0 || controlDisplacementM[i][2] != 0)
				activateAround(m.controls[i]);
		for (int it = 0; it < m.options.aoiPropagationSteps; ++it) {
			const size_t count = w.active.size();
			for (size_t a = 0; a < count; ++a) {
				uint32_t vtx = w.active[a];
				double sw = 0, acc[3] = {0, 0, 0};
				for (uint32_t e = m.adjStart[vtx]; e < m.adjStart[vtx + 1]; ++e) {
					uint32_t j = m.adj[e];
					double wj = (m.isControl[j] ? m.options.aoiControlWeight : 1.0) * m.adjInvLen[e];
					sw += wj;
					for (int k = 0; k < 3; ++k)
						acc[k] += wj * w.d[j][k];
				}
				for (int k = 0; k < 3; ++k)
					w.dNext[vtx][k] = sw > 0 ? acc[k] / sw : 0.0;
			}
			for (size_t a = 0; a < count; ++a) {
				uint32_t vtx = w.active[a];
				w.d[vtx] = w.dNext[vtx];
				if (w.inActive[vtx] == 1 && (w.d[vtx][0] != 0 || w.d[vtx][1] != 0 || w.d[vtx][2] != 0)) {
					w.inActive[vtx] = 2; /* reached: its neighbours join the next sweep */
					activateAround(vtx);
				}
			}
		}
		/* Eq. 13: delta_v = min(|d_v| s, 1). */
		const double s = maxD > 0 ? m.options.aoiScale / maxD : 0.0;
		if (factors)
			factors->resize(m.n);
		Eigen::VectorXd factor(m.n);
		for (size_t vtx = 0; vtx < m.n; ++vtx) {
			factor[vtx] = std::min(std::hypot(w.d[vtx][0], w.d[vtx][1], w.d[vtx][2]) * s, 1.0);
			if (factors)
				(*factors)[vtx] = static_cast<float>(factor[vtx]);
		}
		/* Process 1, step 4: rotate the Laplacian coordinates with the surface inside the AOI,
		 * keep their lengths, and keep the neutral ones outside. */
		for (int it = 0; it < m.options.iterations; ++it) {
			w.lp = m.laplacian * w.v;
			for (size_t vtx = 0; vtx < m.n; ++vtx) {
				double len = w.lp.row(vtx).norm();
				double f = factor[vtx];
				if (len > 1e-15)
					w.l.row(vtx) = f * (m.l0Norm[vtx] / len) * w.lp.row(vtx) + (1 - f) * m.l0.row(vtx);
				else
					w.l.row(vtx) = m.l0.row(vtx);
			}
			if (m.options.convergenceM > 0)
				w.vPrev = w.v;
			solve(w.l);
			++w.solves;
			/* Stop once an iteration moves no vertex by more than convergenceM. */
			if (m.options.convergenceM > 0 && (w.v - w.vPrev).cwiseAbs().maxCoeff() < m.options.convergenceM)
				break;
		}
	}
	deltasM.resize(m.n);
	for (size_t vtx = 0; vtx < m.n; ++vtx)
		for (int k = 0; k < 3; ++k)
			deltasM[vtx][k] = static_cast<float>(w.v(vtx, k) - m.v0(vtx, k));
	return 0;
}

std::vector<uint32_t> componentRoots(const Mesh &mesh)
{
	std::vector<uint32_t> parent(mesh.positions.size());
	std::iota(parent.begin(), parent.end(), 0u);
	auto find = [&parent](uint32_t x) {
		while (parent[x] != x)
			x = parent[x] = parent[parent[x]];
		return x;
	};
	for (const auto &t : mesh.triangles) {
		parent[find(t[0])] = find(t[1]);
		parent[find(t[1])] = find(t[2]);
	}
	for (uint32_t v = 0; v < parent.size(); ++v)
		parent[v] = find(v);
	return parent;
}

} /* namespace facekiosk::pipeline */
