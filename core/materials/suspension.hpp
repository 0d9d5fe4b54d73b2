#pragma once
/// \file suspension.hpp
/// LFT layer: anisotropic viscous fibre suspension with penalty pressure.
///
/// Seed paper equations: deviatoric stress tau = eta : D, Eq. (10), with either the full
/// anisotropic viscosity tensor, Eq. (11), or the informed isotropic (IISO) scalar viscosity,
/// Eqs. (12)-(14); total stress sigma = -p I + tau, Eq. (16); penalty pressure
/// p = -kappa (J - 1), Eq. (17), with a fixed kappa or the adaptive kappa of Eq. (19).
/// D is taken trace-free (D' = dev D): the theory is that of an incompressible suspension and
/// the penalty term carries the volumetric part.
#include <array>
#include <string>

#include "core/materials/orientation/orientation.hpp"
#include "core/tensor.hpp"

namespace lamiflow {

enum class ViscosityModel { iiso, tensor };
/// Penalty modulus: fixed (Eq. 17 with the case's kappa), adaptive (Eq. 19), or limit: per
/// element, kappa raised from the case's value wherever |J - 1| exceeds half of
/// volume_tolerance, so that the near-incompressibility holds to that tolerance whatever the
/// pressure the flow needs (core/simulation/penalty.cpp).
enum class KappaMode { fixed, adaptive, limit };
/// Hourglass control of the suspension (README of core, "Hourglass control"): the
/// co-rotated physical viscosity of the modes without their parasitic shear, or the
/// Flanagan-Belytschko viscous form eta sqrt(A_max).
enum class HourglassModel { physical, viscous };

/// Validated parameters of a suspension material (units: MPa*s, MPa, tonne/mm^3).
struct SuspensionParams {
  double eta_E = 4.7;          ///< extensional viscosity along the fibres, MPa*s (Table 2)
  double eta_S = 0.094;        ///< shear viscosity, MPa*s (Table 2: eta_E / 50)
  double kappa = 88.7;         ///< penalty bulk modulus, MPa (Table 2); initial value when adaptive
  double density = 1.455e-9;   ///< tonne/mm^3 (Table 2)
  ViscosityModel viscosity = ViscosityModel::iiso;
  KappaMode kappa_mode = KappaMode::fixed;
  double volume_tolerance = 0.03;  ///< kappa_mode limit: the |J - 1| the penalty is raised to hold (-)
  orientation::Params orientation;  ///< model, closure, xi, C_I, RSC factor
  orientation::Scheme scheme = orientation::Scheme::euler;
  Sym3<double> A0{0.5, 0.5, 0.0, 0.0, 0.0, 0.0};  ///< initial orientation (Eq. 15: planar isotropic)
  double hourglass = 1.0;      ///< hourglass coefficient (-): physical: fraction of the physical viscosity (1: the physical value); viscous: FB coefficient (the case's default 0.1)
  HourglassModel hourglass_model = HourglassModel::physical;
};

/// Throws std::invalid_argument naming the parameter, value and admissible range.
void validate(const SuspensionParams& p, const std::string& where);

/// Upper bound of the effective extensional "viscous modulus" (MPa*s) used for the stable
/// step: 4/3 max(eta_S, eta_E/3). Under IISO eta <= eta_S + (eta_E - 3 eta_S)/3 = eta_E/3
/// (Eq. 14 with the quadratic closure), and the full tensor's stiffest uniaxial-strain
/// tangent is 4/9 eta_E (Eq. 11): both give this bound.
inline double viscous_modulus_bound(const SuspensionParams& p) {
  const double eta = p.eta_E / 3.0 > p.eta_S ? p.eta_E / 3.0 : p.eta_S;
  return 4.0 / 3.0 * eta;
}

/// Viscous modulus (MPa*s) of an element with orientation A for the stable step and mass
/// scaling: 4/3 eta_max(A), eta_max the largest viscosity over trace-free D. With the
/// quadratic closure D:A4:D = (A:D)^2 <= |dev A|^2 D:D (Cauchy-Schwarz), so under Eq. (14)
/// and Eq. (11) alike eta_max = eta_S + (eta_E - 3 eta_S) |dev A|^2 / 2: 0.462 MPa*s for the
/// planar isotropic A0 of Table 2 instead of the bound eta_E/3 = 1.567 reached only by aligned
/// fibres (|dev A|^2 = 2/3). The value used is 1.25 times that: the IISO tangent (Eq. 14
/// differentiated in D) is not symmetric, its symmetric part reaching (1 + sqrt 2)/2 = 1.21
/// times the fibre term, and with isotropic A (eta_max = eta_S) the element estimate of the
/// step was measured critical at 0.95 of its value (block25, V9 test); capped by the bound.
/// Other closures: viscous_modulus_bound.
/// The quadratic-closure value before the cap by viscous_modulus_bound: T = double or a pack.
template <class T>
inline T viscous_modulus_quadratic(const SuspensionParams& p, const Sym3<T>& A) {
  const double c = p.eta_E - 3.0 * p.eta_S > 0.0 ? p.eta_E - 3.0 * p.eta_S : 0.0;
  const T tr = A.xx + A.yy + A.zz;
  const T a2 = A.xx * A.xx + A.yy * A.yy + A.zz * A.zz + 2.0 * (A.xy * A.xy + A.xz * A.xz + A.yz * A.yz);
  const T dev2 = a2 - tr * tr / 3.0;
  return (1.25 * 4.0 / 3.0) * (p.eta_S + (0.5 * c) * dev2);
}
inline double viscous_modulus(const SuspensionParams& p, const Sym3<double>& A) {
  const double bound = viscous_modulus_bound(p);
  if (p.orientation.closure != orientation::Closure::quadratic) return bound;
  const double ev = viscous_modulus_quadratic(p, A);
  return ev < bound ? ev : bound;
}

/// IISO viscosity, Eq. (14): eta = eta_S + (eta_E - 3 eta_S) D:A4:D / (2 D:D), given
/// dad = D:A4:D and dd = D:D (D trace-free). Returns eta_S for a vanishing D.
template <class T>
inline T iiso_viscosity(T eta_E, T eta_S, T dad, T dd) {
  const T tiny = T(1e-300);
  return eta_S + (eta_E - T(3) * eta_S) * dad / (T(2) * (dd > tiny ? dd : tiny));
}

/// Full-tensor deviatoric stress, Eq. (11) applied to a trace-free D:
/// tau = (eta_E - 3 eta_S) A4:D + (eta_S - eta_E/3) (A:D) I + 2 eta_S D.
template <class T>
inline Sym3<T> tensor_viscous_stress(T eta_E, T eta_S, const Sym3<T>& a4d, T ad, const Sym3<T>& d) {
  const T c1 = eta_E - T(3) * eta_S;
  const T c2 = (eta_S - eta_E / T(3)) * ad;
  const T c3 = T(2) * eta_S;
  return {c1 * a4d.xx + c2 + c3 * d.xx, c1 * a4d.yy + c2 + c3 * d.yy, c1 * a4d.zz + c2 + c3 * d.zz,
          c1 * a4d.xy + c3 * d.xy,      c1 * a4d.xz + c3 * d.xz,      c1 * a4d.yz + c3 * d.yz};
}

}  // namespace lamiflow
