/// The step loop allocates nothing (issue "One step, thin app"): every heap allocation of
/// the process is counted (global operator new replaced in this test program), and 3,000
/// production steps of the small battery-carrier tray (contact with both molds, dynamic mass
/// scaling every 100 steps, the limited penalty every 10, history samples with the element
/// quality every few steps, the column remap every 20) after a warm-up must add none. The warm-up covers what is set up
/// once: the first history sample names its series and reserves them for the run.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "tests/support/run_case.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace lamiflow::test {
namespace {

TEST(AllocationFree, StepsOfTheSmallTrayAllocateNothing) {
  std::vector<std::string> sets = SMALL_TRAY;
  sets.push_back("materials.lft.kappa_mode=\"limit\"");
  sets.push_back("time.remap_interval=20");  // the column remap of the LFT layers, every 20 steps
  const long at_start = g_allocations.load();
  Simulation sim(scene_model("battery_carrier.toml", sets));
  sim.advance_steps(300);
  const long before = g_allocations.load();
  EXPECT_GT(before - at_start, 100) << "the counter counts (set-up allocates)";
  sim.advance_steps(3000);
  const long during = g_allocations.load() - before;
  EXPECT_EQ(during, 0) << "allocations in 3,000 steps";
  EXPECT_GT(sim.history().at("time").size(), 10u) << "history samples were taken";
}

}  // namespace
}  // namespace lamiflow::test
