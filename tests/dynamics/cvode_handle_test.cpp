// The optimized N_Vector operations of dynamics/cvode_handle.hpp against SUNDIALS' own
// serial ones: every operation, every special case of the coefficients (±1, equal,
// opposite, general) and every aliasing pattern CVODE uses must give the library's bits,
// or CVODE's step sequence (and the validation tables) would change.
#include <catch2/catch.hpp>

#include <cstring>
#include <vector>

#include "common/random.hpp"
#include "dynamics/cvode_handle.hpp"

using namespace fizzy;

namespace {
// A set of vectors of one length, the optimized ones and the library's side by side.
struct Pair {
  Pair(sunindextype n, SUNContext ctx, bool avx2)
      : fast(new_cvode_vector(n, ctx, avx2)), ref(N_VNew_Serial(n, ctx)) {
    N_VEnableFusedOps_Serial(ref, SUNTRUE);
  }
  ~Pair() {
    N_VDestroy(fast);
    N_VDestroy(ref);
  }
  Pair(const Pair&) = delete;
  Pair& operator=(const Pair&) = delete;
  N_Vector fast, ref;
};

void fill(Pair& p, Rng& rng) {
  const sunindextype n = NV_LENGTH_S(p.ref);
  for (sunindextype i = 0; i < n; ++i) {
    const double v = rng.normal() * (i % 3 == 0 ? 1e3 : 1.0);
    NV_DATA_S(p.fast)[i] = v;
    NV_DATA_S(p.ref)[i] = v;
  }
}

bool same_bits(const Pair& p) {
  return std::memcmp(NV_DATA_S(p.fast), NV_DATA_S(p.ref),
                     sizeof(double) * static_cast<std::size_t>(NV_LENGTH_S(p.ref))) == 0;
}
}  // namespace

TEST_CASE("cvode vectors: the optimized operations give the serial library's bits", "[cvode]") {
  SUNContext ctx = nullptr;
  REQUIRE(SUNContext_Create(nullptr, &ctx) == 0);
  Rng rng(16);
  const double coefs[] = {1.0, -1.0, 0.0, 2.5, -2.5, 0.3, 1.0 / 3.0};
  for (const bool avx2 : {true, false}) {  // the AVX2 build (where the CPU has it), the baseline
  for (sunindextype n : {11, 17, 5}) {  // the two fixed lengths and the general loop
    INFO("length " << n << (avx2 ? " (AVX2 allowed)" : " (baseline)"));
    Pair x(n, ctx, avx2), y(n, ctx, avx2), z(n, ctx, avx2), w(n, ctx, avx2);
    auto refill = [&] {
      for (Pair* p : {&x, &y, &z, &w}) fill(*p, rng);
    };
    // N_VLinearSum: z = a x + b y, with z distinct, z = x and z = y.
    for (double a : coefs) {
      for (double b : coefs) {
        for (int alias = 0; alias < 3; ++alias) {
          INFO("a " << a << " b " << b << " alias " << alias);
          refill();
          Pair& out = alias == 0 ? z : alias == 1 ? x : y;
          N_VLinearSum(a, x.fast, b, y.fast, out.fast);
          N_VLinearSum(a, x.ref, b, y.ref, out.ref);
          CHECK(same_bits(out));
        }
      }
    }
    for (double c : coefs) {
      INFO("c " << c);
      refill();
      N_VScale(c, x.fast, z.fast);
      N_VScale(c, x.ref, z.ref);
      CHECK(same_bits(z));
      N_VScale(c, x.fast, x.fast);
      N_VScale(c, x.ref, x.ref);
      CHECK(same_bits(x));
      N_VConst(c, z.fast);
      N_VConst(c, z.ref);
      CHECK(same_bits(z));
    }
    refill();
    CHECK(N_VWrmsNorm(x.fast, w.fast) == N_VWrmsNorm(x.ref, w.ref));
    // The fused operations with 1, 2 and 4 vectors, output distinct or the first input.
    for (int nvec : {1, 2, 4}) {
      for (double c0 : {1.0, 0.7}) {
        INFO("nvec " << nvec << " c0 " << c0);
        std::vector<double> c = {c0, -1.0, 0.25, 3.0};
        Pair* in[4] = {&x, &y, &w, &z};
        for (int out_is_x0 = 0; out_is_x0 < 2; ++out_is_x0) {
          refill();
          Pair out(n, ctx, avx2);
          fill(out, rng);
          N_Vector Xf[4], Xr[4];
          for (int i = 0; i < nvec; ++i) {
            Xf[i] = in[i]->fast;
            Xr[i] = in[i]->ref;
          }
          Pair& target = out_is_x0 ? x : out;
          N_VLinearCombination(nvec, c.data(), Xf, target.fast);
          N_VLinearCombination(nvec, c.data(), Xr, target.ref);
          CHECK(same_bits(target));
        }
        // N_VScaleAddMulti, Z = Y (in place) and Z distinct; N_VScaleVectorArray likewise.
        refill();
        Pair z1(n, ctx, avx2), z2(n, ctx, avx2), z3(n, ctx, avx2), z4(n, ctx, avx2);
        Pair* outs[4] = {&z1, &z2, &z3, &z4};
        N_Vector Yf[4], Yr[4], Zf[4], Zr[4];
        for (int i = 0; i < nvec; ++i) {
          Yf[i] = in[i]->fast;
          Yr[i] = in[i]->ref;
          Zf[i] = outs[i]->fast;
          Zr[i] = outs[i]->ref;
        }
        N_VScaleAddMulti(nvec, c.data(), w.fast, Yf, Zf);
        N_VScaleAddMulti(nvec, c.data(), w.ref, Yr, Zr);
        for (int i = 0; i < nvec; ++i) CHECK(same_bits(*outs[i]));
        N_VScaleAddMulti(nvec, c.data(), w.fast, Yf, Yf);
        N_VScaleAddMulti(nvec, c.data(), w.ref, Yr, Yr);
        for (int i = 0; i < nvec; ++i) CHECK(same_bits(*in[i]));
        N_VScaleVectorArray(nvec, c.data(), Yf, Zf);
        N_VScaleVectorArray(nvec, c.data(), Yr, Zr);
        for (int i = 0; i < nvec; ++i) CHECK(same_bits(*outs[i]));
        N_VScaleVectorArray(nvec, c.data(), Yf, Yf);
        N_VScaleVectorArray(nvec, c.data(), Yr, Yr);
        for (int i = 0; i < nvec; ++i) CHECK(same_bits(*in[i]));
      }
    }
    // Clones carry the optimized operations.
    N_Vector clone = N_VClone(x.fast);
    CHECK(clone->ops->nvlinearsum == x.fast->ops->nvlinearsum);
    CHECK(clone->ops->nvlinearsum != x.ref->ops->nvlinearsum);
    N_VDestroy(clone);
  }
  }
  SUNContext_Free(&ctx);
}
