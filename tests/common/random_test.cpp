// common/random.hpp: SplitMix64, xoshiro256** and the derived streams against an independent
// implementation (Python integers, from the algorithms' published definitions: Vigna,
// https://prng.di.unimi.it/splitmix64.c and xoshiro256starstar.c), and the stream contract
// (the same seed gives the same numbers; sub-streams differ).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <set>

#include "common/random.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;

TEST_CASE("splitmix64 and xoshiro256** give the reference sequences", "[common][random]") {
  // SplitMix64 from state 0: the reference outputs of splitmix64.c.
  std::uint64_t x = 0;
  CHECK(splitmix64(x) == 0xe220a8397b1dcdafULL);
  CHECK(splitmix64(x) == 0x6e789e6aa1b965f4ULL);
  CHECK(splitmix64(x) == 0x06c45d188009454fULL);
  // xoshiro256** seeded by four SplitMix64 outputs of the seed (Python, see above).
  Rng a(0);
  CHECK(a.next() == 0x99ec5f36cb75f2b4ULL);
  CHECK(a.next() == 0xbf6e1f784956452aULL);
  CHECK(a.next() == 0x1a5f849d4933e6e0ULL);
  CHECK(a.next() == 0x6aa594f1262d2d2cULL);
  Rng b(2026);
  CHECK(b.next() == 0x92e011592e98ae15ULL);
  CHECK(b.next() == 0x489f37946d6d18d8ULL);
  CHECK(b.next() == 0xd0009e279d9cdedaULL);
  // Sub-streams: seed ^ (0xD1B54A32D192ED03 (i + 1)), two SplitMix64 steps.
  CHECK(derive_seed(7, 0) == 0xd11f5a75f7215b2aULL);
  CHECK(derive_seed(7, 1) == 0xb434b225e96a3b06ULL);
  CHECK(derive_seed(7, 2) == 0xa503ef88e857d4c3ULL);
}

TEST_CASE("uniform and normal draws follow from the 64-bit stream", "[common][random]") {
  // 53 high bits times 2^-53 (exact), Python's values for seed 5.
  Rng u(5);
  CHECK(u.uniform() == 0.2884112281702357);
  CHECK(u.uniform() == 0.6020823331320106);
  // Box-Muller of those two uniforms: sqrt(-2 ln u1) cos(2 pi u2) (Python's libm; the C
  // library may differ in the last bits of log and cos).
  Rng n(5);
  CHECK(n.normal() == Approx(-1.26353413109432).epsilon(test::kLibmRel));
  // One normal consumes exactly two uniforms: the stream position depends on the call count.
  Rng m(5);
  m.normal();
  Rng v(5);
  v.uniform();
  v.uniform();
  CHECK(m.next() == v.next());
  Rng w(9);
  for (int i = 0; i < 1000; ++i) {
    const double r = w.uniform(-2.0, 3.0);
    REQUIRE((r >= -2.0 && r < 3.0));
  }
}

TEST_CASE("the same seed repeats its stream; derived streams are distinct", "[common][random]") {
  Rng a(42), b(42);
  for (int i = 0; i < 100; ++i) REQUIRE(a.next() == b.next());
  std::set<std::uint64_t> seeds;
  for (std::uint64_t i = 0; i < 1000; ++i) seeds.insert(derive_seed(42, i));
  CHECK(seeds.size() == 1000);
  CHECK(derive_seed(42, 0) != derive_seed(43, 0));
}
