// The element kernels compiled for AVX-512 next to the build's ISA (core/element/chunk_kernels.hpp):
// the two sets give the same run to round-off, the selection refuses what the CPU or build
// lacks, and the AVX-512 object defines no symbol that the rest of the program could pick up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/element/chunk_kernels.hpp"
#include "tests/support/run_case.hpp"

using namespace lamiflow;

namespace {

bool has(const std::vector<std::string>& v, const std::string& s) { return std::find(v.begin(), v.end(), s) != v.end(); }

/// Restores the automatic choice after a test.
struct IsaGuard {
  ~IsaGuard() { kernel::select_kernel_isa("auto"); }
};

// The small tray of the tests (test::SMALL_TRAY: suspension and woven layers, contact), pressed
// for 1 s of its 2.2 s stroke.
std::vector<std::string> small_tray_first_second() {
  auto sets = test::SMALL_TRAY;
  sets.insert(sets.end(), {"time.end_time=1.0", "output.frames=2"});
  return sets;
}

double max_abs_diff(const std::vector<double>& a, const std::vector<double>& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}
double max_abs(const std::vector<double>& a) {
  double m = 0.0;
  for (double v : a) m = std::max(m, std::abs(v));
  return m;
}

}  // namespace

TEST(KernelIsa, SelectionNamesWhatIsAvailableAndRefusesTheRest) {
  IsaGuard guard;
  const auto avail = kernel::available_kernel_isas();
  ASSERT_FALSE(avail.empty());
  // The build's own set is always there, last; "auto" picks the first (widest).
  kernel::select_kernel_isa("auto");
  EXPECT_EQ(std::string(kernel::chunk_kernels().isa), avail.front());
  kernel::select_kernel_isa(avail.back());
  EXPECT_EQ(std::string(kernel::chunk_kernels().isa), avail.back());
  EXPECT_EQ(kernel::chunk_kernels().width, kernel::W);  // this file is compiled for the build's ISA
  try {
    kernel::select_kernel_isa("sse9");
    FAIL() << "an unknown ISA was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("\"sse9\""), std::string::npos) << m;
    EXPECT_NE(m.find(avail.back()), std::string::npos) << m;
  }
  EXPECT_EQ(std::string(kernel::chunk_kernels().isa), avail.back()) << "a refused name changed the selection";
}

TEST(KernelIsa, Avx512AndBuildKernelsGiveTheSameFormingToRoundOff) {
  const auto avail = kernel::available_kernel_isas();
  if (!has(avail, "avx512")) GTEST_SKIP() << "no AVX-512 kernels in this build or on this CPU";
  IsaGuard guard;
  // One model for both runs, built once (its molds are now the same in every build of it:
  // tests/unit/test_reproducible.cpp).
  const ModelSpec model = test::scene_model("battery_carrier.toml", small_tray_first_second());
  kernel::select_kernel_isa("avx512");
  const auto a = test::run_model(model);
  kernel::select_kernel_isa(avail.back());
  const auto b = test::run_model(model);
  ASSERT_EQ(a->rec.frames.size(), b->rec.frames.size());
  ASSERT_EQ(a->summary.steps, b->summary.steps);
  const auto& fa = a->rec.frames.back();
  const auto& fb = b->rec.frames.back();
  // Both sets run the same IEEE operations lane by lane; they differ only where the compiler
  // fuses a multiply-add differently (one rounding, ~1e-16 relative: measured after 206 steps of
  // the small tray, every history series within 4e-12 relative, most within 5e-16). The
  // forming with contact over a second (10,000 steps) amplifies that: with the viscous
  // hourglass positions 1.7-3.4e-10 mm, stress 2-5e-11 of its largest value; with the physical
  // hourglass (the default: its co-rotated frame and 1/L^2 terms make the element response of a
  // distorted element far stiffer) positions 2e-4 mm of a 500 mm tray, stress 1.4e-5 and A
  // 4.6e-6 (at the end of the whole 2.9 s stroke: final press force 2.5e-6 relative, shape RMS
  // 0.005 mm, A RMS 1e-4). 1e-4 relative (1e-4 in A) leaves about 7 times
  // room and still fails for a wrong lane, whose error is O(1); the agreement at the end of the
  // whole stroke, within the convergence tolerances, is recorded in core/README.md.
  constexpr double TOL_ISA = 1e-4;
  const double span = 500.0;  // tray length (mm)
  EXPECT_LT(max_abs_diff(fa.x, fb.x), TOL_ISA * span);
  EXPECT_LT(max_abs_diff(fa.y, fb.y), TOL_ISA * span);
  EXPECT_LT(max_abs_diff(fa.z, fb.z), TOL_ISA * span);
  for (int k = 0; k < 6; ++k) {
    EXPECT_LT(max_abs_diff(fa.sig[k], fb.sig[k]), TOL_ISA * max_abs(fa.sig[k]) + 1e-12) << "stress " << k;
    EXPECT_LT(max_abs_diff(fa.A[k], fb.A[k]), TOL_ISA) << "orientation " << k;
  }
  EXPECT_LT(max_abs_diff(fa.p, fb.p), TOL_ISA * max_abs(fa.p) + 1e-12);
  const auto& ha = a->sim->history();
  const auto& hb = b->sim->history();
  const double fmax = max_abs(ha.at("press_force"));
  ASSERT_GT(fmax, 0.0);
  // The press force: a contact force sample spikes where a node touches a facet one step
  // earlier or later. Measured over this first second with the woven layer's compression term
  // (core/README.md "WFT orthotropic layer"): the largest single samples, both at the same
  // sample and 1.8 times the force around them, 3.1e-2 apart (1.9e-2 before the term); their
  // 5-sample means (5 ms, 1,005 samples) 1.2e-3 apart; the last samples 1e-5. So the largest of
  // the 5-sample mean within 1e-2 (8 times the measured), the last sample within TOL_ISA.
  auto largest_mean5 = [](const std::vector<double>& p) {
    double m = 0.0;
    for (std::size_t i = 0; i + 5 <= p.size(); ++i)
      m = std::max(m, std::abs((p[i] + p[i + 1] + p[i + 2] + p[i + 3] + p[i + 4]) / 5.0));
    return m;
  };
  const double fm5 = largest_mean5(ha.at("press_force"));
  EXPECT_LT(std::abs(fm5 - largest_mean5(hb.at("press_force"))), 1e-2 * fm5);
  EXPECT_LT(std::abs(ha.at("press_force").back() - hb.at("press_force").back()), TOL_ISA * fmax);
  std::printf("positions %.3g mm, stress xx %.3g of max, A11 %.3g, force %.3g of max\n",
              std::max({max_abs_diff(fa.x, fb.x), max_abs_diff(fa.y, fb.y), max_abs_diff(fa.z, fb.z)}),
              max_abs_diff(fa.sig[0], fb.sig[0]) / max_abs(fa.sig[0]), max_abs_diff(fa.A[0], fb.A[0]),
              max_abs_diff(ha.at("press_force"), hb.at("press_force")) / fmax);
}

TEST(KernelIsa, Avx512ObjectDefinesOnlyItsOwnSymbols) {
#if !defined(LAMIFLOW_AVX512_OBJECT)
  GTEST_SKIP() << "this build has no AVX-512 kernel object";
#else
  // Every symbol the object exports must lie in lamiflow::kernel::avx512 (or be a template
  // instantiated with its types): an inline function or template compiled for AVX-512 under a
  // shared name could be the copy the linker keeps for the whole program, which would then
  // need AVX-512 and be exposed to g++ 12.2's AVX-512 constant bug (core/README.md "Known limitations").
  const std::string cmd = std::string("nm -C --defined-only '") + LAMIFLOW_AVX512_OBJECT + "'";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr) << cmd;
  char line[8192];
  int exported = 0;
  std::string foreign;
  while (std::fgets(line, sizeof line, p)) {
    std::string s(line);
    // "<address> <type> <name>": upper-case types and u are global.
    const auto sp = s.find(' ');
    if (sp == std::string::npos || sp + 2 >= s.size()) continue;
    const char type = s[sp + 1];
    if (!(std::isupper(static_cast<unsigned char>(type)) || type == 'u')) continue;
    ++exported;
    if (s.find("avx512") == std::string::npos) foreign += s;
  }
  const int rc = pclose(p);
  ASSERT_EQ(rc, 0) << cmd;
  EXPECT_GE(exported, 9) << "expected the 8 suspension variants and the woven kernel";
  EXPECT_TRUE(foreign.empty()) << "symbols outside lamiflow::kernel::avx512:\n" << foreign;
#endif
}
