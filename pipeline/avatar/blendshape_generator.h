#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "pipeline/mesh.h"

namespace facekiosk::pipeline {

/** \brief How control-point displacements become a whole-mesh deformation (ALGORITHM.md §7). */
enum class DeformMethod {
	Aoi,       /* the paper's process 1: Laplacian coordinates rotated/rescaled inside each AOI */
	Laplacian, /* the baseline: plain Laplacian deformation with least-squares constraints (one solve) */
};

struct GeneratorOptions {
	DeformMethod method = DeformMethod::Aoi;
	int iterations = 5;           /* process 1, step 4: at most this many */
	double convergenceM = 1e-6;   /* stop iterating once no vertex moves by more (0: always `iterations`) */
	int aoiPropagationSteps = 40; /* Jacobi sweeps of eq. 12: how far an AOI reaches (in rings) */
	double aoiControlWeight = 10; /* eq. 12: a control neighbour's weight; other neighbours weigh 1 */
	double aoiScale = 5.0;        /* eq. 13: s = aoiScale / max |control displacement| */
	/* Least-squares constraints (normal equations of |M V - L|^2 + c^2 |V_c - T|^2), as the paper.
	 * Exact constraints reproduce every free vertex's Laplacian coordinates, which leaves process 1
	 * nothing to rotate: AOI then equals the plain Laplacian (measured in docs/avatars.md). */
	bool softConstraints = true;
	double constraintWeight = 100; /* least-squares weight of the control-point constraints (soft only) */
};

/**
 * \brief Generates blendshapes of one neutral mesh from control-point displacements by cotangent-
 * Laplacian deformation. The constrained normal equations are factorised once (Eigen
 * SimplicialLDLT) in create(); every iteration of every shape is a back-substitution.
 *
 * Components of the mesh without control points (eyeballs, teeth) are held in place by a tiny
 * regulariser; the caller decides whether they follow (see buildAvatar()).
 */
class BlendshapeGenerator
{
public:
	/**
	 * \param neutral the neutral mesh (positions and triangles are used)
	 * \param controls the control-point vertex indices (68 iBUG landmarks for an avatar)
	 * \param error receives a one-line description on failure (non-manifold edge, bad index, ...)
	 * \return nullptr on failure
	 */
	static std::unique_ptr<BlendshapeGenerator> create(const Mesh &neutral, std::span<const uint32_t> controls,
							   const GeneratorOptions &options, std::string *error);
	~BlendshapeGenerator();

	/**
	 * \brief One blendshape: `controlDisplacementM[i]` moves control point i; `deltasM` receives the
	 * displacement of every vertex (resized to the vertex count). \return 0 or -EINVAL
	 */
	[[nodiscard]] int generate(std::span<const std::array<float, 3>> controlDisplacementM,
				   std::vector<std::array<float, 3>> &deltasM);

	/**
	 * \brief Many blendshapes at once on `threads` threads sharing the one factorisation (68 control
	 * points each). \return 0 or -EINVAL
	 */
	[[nodiscard]] int generateBatch(std::span<const std::array<std::array<float, 3>, 68>> controls,
					std::vector<std::vector<std::array<float, 3>>> &deltasM, int threads);

	/** \brief Per vertex, the last shape's deformation factor delta_v (eq. 13; empty for Laplacian). */
	const std::vector<float> &lastDeformationFactors() const { return lastFactors_; }
	/** \brief Per vertex, whether its connected component holds a control point. */
	const std::vector<bool> &controlled() const { return controlled_; }
	/** \brief Back-substitutions so far (one per solve of process 1; fewer when iterations converge). */
	size_t solveCount() const { return solves_; }

	struct Impl;

private:
	BlendshapeGenerator() = default;
	std::unique_ptr<Impl> impl_;
	std::vector<float> lastFactors_;
	size_t solves_ = 0;
	std::vector<bool> controlled_;
};

/**
 * \brief Checks a mesh for the generator: indices in range, no degenerate (repeated-vertex) triangle,
 * no edge shared by more than two triangles. \return empty when fine, else the first problem
 */
std::string checkManifold(const Mesh &mesh);

/** \brief The connected component of every vertex (edge-connected through triangles), as one root vertex
 * index per vertex: two vertices are in the same component exactly when their roots are equal. */
std::vector<uint32_t> componentRoots(const Mesh &mesh);

} /* namespace facekiosk::pipeline */
