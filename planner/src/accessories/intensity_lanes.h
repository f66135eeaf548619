#pragma once
// The accessory searches' lane loops: four intensities of one candidate side by side, lane
// l one intensity (accessory_lights.cpp, PearsonAgainst::lanes and the detail search),
// vectorised with Google Highway and dispatched at run time to the widest instruction set
// the machine has. Each lane's arithmetic is the scalar code's, operation for operation
// (IEEE add, multiply, divide, square root, no multiply-add: the file builds with
// -ffp-contract=off), so every instruction set gives the same doubles. Internal to the
// planner.

#include <cstddef>
#include <cstdint>

namespace keylight::accessory {

inline constexpr int kIntensityLanes = 4;

// P_detail (Eq. 16 with w_detail) of each lane: sum_i pw_i |base_i + I_l vec_i| / total_l,
// in element order (base and vec: n interleaved (x, y) pairs).
void detailPerceptibilityLanes(const double* pw, const double* base, const double* vec, std::size_t n,
                               const double* intensity, const double* total, double* p);

// The three passes of PearsonAgainst::operator() for each lane (y interleaved, read at
// index[j] for j < m, with the weights wi and wi dx): the sums of wi and wi y, the
// largest |y|, then the spread about the mean, then the sums of squares and products.
void pearsonPassesLanes(const double* y, const std::uint32_t* index, const double* wi, const double* wdx, std::size_t m,
                        double* sw_out, double* swy, double* max_y, double* dy_max, double* syy, double* sxy,
                        bool* finite);

}  // namespace keylight::accessory
