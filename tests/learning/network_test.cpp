#include <catch2/catch.hpp>

#include <thread>

#include "common/random.hpp"
#include "learning/network.hpp"
#include "learning/optim.hpp"
#include "tests/tolerances.hpp"

using namespace fizzy;
using namespace fizzy::learning;

namespace {

Matrix random_matrix(Rng& rng, Eigen::Index r, Eigen::Index c, double scale = 1.0) {
  Matrix m(r, c);
  for (Eigen::Index j = 0; j < c; ++j)
    for (Eigen::Index i = 0; i < r; ++i) m(i, j) = scale * rng.normal();
  return m;
}

// Scalar test loss L = Σ C ⊙ net(x): dL/dout = C.
double loss(const Network& net, const Matrix& x, const Matrix& c) {
  NetworkWorkspace ws;
  net.forward(x, ws);
  return (ws.output().array() * c.array()).sum();
}

void check_gradients(Network net, int batch, int max_params, std::uint64_t seed) {
  Rng rng(seed);
  net.init_uniform_fan_in(rng);
  // Random (fan-in) biases keep ReLU inputs away from the kink at 0.
  const Matrix x = random_matrix(rng, net.input_dim(), batch);
  const Matrix c = random_matrix(rng, net.output_dim(), batch);
  NetworkWorkspace ws;
  net.forward(x, ws);
  Vector grad = Vector::Zero(net.num_params());
  Matrix grad_x;
  net.backward(c, ws, &grad, &grad_x);
  const double h = test::kNetworkFiniteDiffStep;
  const Eigen::Index n = net.num_params();
  const Eigen::Index stride = std::max<Eigen::Index>(1, n / max_params);
  for (Eigen::Index k = 0; k < n; k += stride) {
    Network p = net, m = net;
    p.params()[k] += h;
    m.params()[k] -= h;
    const double fd = (loss(p, x, c) - loss(m, x, c)) / (2 * h);
    INFO("param " << k);
    REQUIRE(grad[k] == Approx(fd).epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
  }
  for (Eigen::Index i = 0; i < x.rows(); ++i) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) {
      Matrix xp = x, xm = x;
      xp(i, j) += h;
      xm(i, j) -= h;
      const double fd = (loss(net, xp, c) - loss(net, xm, c)) / (2 * h);
      INFO("input " << i << "," << j);
      REQUIRE(grad_x(i, j) == Approx(fd).epsilon(test::kNetworkFiniteDiffRel).margin(test::kNetworkFiniteDiffRel));
    }
  }
}

}  // namespace

TEST_CASE("MLP gradients match finite differences (tanh and ReLU)", "[learning][network]") {
  check_gradients(Network(NetworkSpec::Mlp(4, {7, 5}, 3, Activation::kTanh)), 5, 100000, 1);
  check_gradients(Network(NetworkSpec::Mlp(4, {7, 5}, 3, Activation::kRelu)), 5, 100000, 2);
  check_gradients(Network(NetworkSpec::Mlp(3, {}, 2, Activation::kTanh)), 2, 100000, 3);
}

TEST_CASE("Two-branch gradients match finite differences", "[learning][network]") {
  // A small two-branch net with every feature: shuffled inputs, an input used by no
  // branch, a branch without hidden layers, a trunk.
  NetworkSpec s;
  s.input_dim = 6;
  s.branches = {{{0, 2, 4}, {5, 4}}, {{3, 1}, {}}};
  s.trunk = {6};
  s.output_dim = 2;
  s.activation = Activation::kTanh;
  check_gradients(Network(s), 4, 100000, 4);
  // The paper's network with SAC's action input (12 obs + 1 action), sampled parameters.
  check_gradients(Network(NetworkSpec::TwoBranch(12, 2, 1, 1)), 3, 400, 5);
}

TEST_CASE("Two-branch layout follows the paper", "[learning][network]") {
  const Network net(NetworkSpec::TwoBranch(12, 2, 0, 1));
  const auto& L = net.layers();
  REQUIRE(L.size() == 6);
  CHECK((L[0].in == 10 && L[0].out == 256));
  CHECK((L[1].in == 256 && L[1].out == 128));
  CHECK((L[2].in == 2 && L[2].out == 32));
  CHECK((L[3].in == 32 && L[3].out == 32));
  CHECK((L[4].in == 160 && L[4].out == 128));
  CHECK((L[5].in == 128 && L[5].out == 1 && !L[5].hidden));
}

TEST_CASE("Forward passes reuse the workspace", "[learning][network]") {
  Network net(NetworkSpec::TwoBranch(12, 2, 0, 1));
  Rng rng(7);
  net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
  NetworkWorkspace ws;
  const Matrix x = random_matrix(rng, 12, 16);
  net.forward(x, ws);
  const double* out = ws.output().data();
  const double* first = ws.d.act[0].data();
  const Matrix y = ws.output();
  net.forward(x, ws);
  CHECK(ws.output().data() == out);
  CHECK(ws.d.act[0].data() == first);
  CHECK((ws.output() - y).norm() == 0.0);
}

TEST_CASE("float32 passes agree with float64 and follow parameter changes", "[learning][network]") {
  Network net(NetworkSpec::TwoBranch(12, 2, 1, 2));
  Rng rng(11);
  net.init_uniform_fan_in(rng);
  const Matrix x = random_matrix(rng, 13, 40);
  const Matrix c = random_matrix(rng, 2, 40);
  NetworkWorkspace wd, wf(Precision::kFloat32);
  auto pass = [&](NetworkWorkspace& ws, Vector& g, Matrix& gx) {
    net.forward(x, ws);
    g = Vector::Zero(net.num_params());
    net.backward(c, ws, &g, &gx);
    return Matrix(ws.output());
  };
  Vector gd, gf;
  Matrix gxd, gxf;
  Matrix yd = pass(wd, gd, gxd), yf = pass(wf, gf, gxf);
  const double tol = test::kFloat32PassRel;
  CHECK((yf - yd).norm() <= tol * yd.norm());
  CHECK((gf - gd).norm() <= tol * gd.norm());
  CHECK((gxf - gxd).norm() <= tol * gxd.norm());
  // Gradients accumulate into the caller's vector in both precisions.
  Vector twice = gf;
  net.forward(x, wf);
  net.backward(c, wf, &twice, nullptr);
  CHECK((twice - 2.0 * gf).norm() <= 1e-12 * gf.norm());

  // Writing through params() (what Adam does) must reach the float32 copy on the next pass;
  // a stale copy would reproduce the old output.
  net.params() *= 0.5;
  yd = pass(wd, gd, gxd);
  yf = pass(wf, gf, gxf);
  CHECK((yf - yd).norm() <= tol * yd.norm());
  // A copy of the network with other parameters, passed through the same workspace.
  Network other = net;
  other.init_uniform_fan_in(rng);
  NetworkWorkspace od;
  other.forward(x, od);
  other.forward(x, wf);
  CHECK((wf.output() - od.output()).norm() <= tol * od.output().norm());
}

TEST_CASE("Concurrent passes give the single-thread results", "[learning][network]") {
  // Policies are evaluated on several threads at once: the BLAS underneath must be safe to
  // call concurrently (libopenblas0-serial is not and fails this test).
  Network net(NetworkSpec::TwoBranch(12, 2, 0, 1));
  Rng rng(12);
  net.init_orthogonal(rng, std::sqrt(2.0), 1.0);
  std::vector<Matrix> xs;
  for (int b : {1, 16, 64, 256}) xs.push_back(random_matrix(rng, 12, b));
  for (Precision p : {Precision::kFloat64, Precision::kFloat32}) {
    std::vector<Matrix> ref;
    for (const Matrix& x : xs) {
      NetworkWorkspace ws(p);
      net.forward(x, ws);
      ref.push_back(ws.output());
    }
    std::vector<int> mismatches(3, 0);
    std::vector<std::thread> threads;
    for (int t = 0; t < 3; ++t) {
      threads.emplace_back([&, t] {
        NetworkWorkspace ws(p);
        for (int it = 0; it < 300; ++it) {
          const std::size_t k = static_cast<std::size_t>(it + t) % xs.size();
          net.forward(xs[k], ws);
          if (ws.output() != ref[k]) ++mismatches[static_cast<std::size_t>(t)];
        }
      });
    }
    for (auto& th : threads) th.join();
    CHECK(mismatches == std::vector<int>(3, 0));
  }
}

TEST_CASE("Orthogonal initialization", "[learning][network]") {
  Network net(NetworkSpec::Mlp(3, {8}, 2, Activation::kTanh));
  Rng rng(9);
  net.init_orthogonal(rng, 2.0, 0.5);
  const auto& l0 = net.layers()[0];  // 8 x 3: orthonormal columns times the gain
  const Eigen::Map<const Matrix> w0(net.params().data() + l0.w_offset, l0.out, l0.in);
  CHECK((w0.transpose() * w0 - 4.0 * Matrix::Identity(3, 3)).norm() < test::kAlgebraAbs);
  const auto& l1 = net.layers()[1];  // 2 x 8: orthonormal rows
  const Eigen::Map<const Matrix> w1(net.params().data() + l1.w_offset, l1.out, l1.in);
  CHECK((w1 * w1.transpose() - 0.25 * Matrix::Identity(2, 2)).norm() < test::kAlgebraAbs);
}

TEST_CASE("Network spec JSON round trip and validation", "[learning][network]") {
  const NetworkSpec s = NetworkSpec::TwoBranch(12, 2, 1, 3, Activation::kRelu);
  const NetworkSpec t = NetworkSpec::FromJson(s.ToJson(), "spec");
  CHECK(t.ToJson() == s.ToJson());
  NetworkSpec bad = s;
  bad.branches[0].inputs.push_back(40);
  std::string why;
  CHECK_FALSE(bad.IsValid(&why));
  CHECK(why.find("index") != std::string::npos);
}

TEST_CASE("Adam first step and bias correction", "[learning][optim]") {
  // After one step m̂ = g, v̂ = g², so θ moves by lr g / (|g| + ε).
  Adam adam(2, {});
  Vector theta(2), g(2);
  theta << 1.0, -2.0;
  g << 0.5, -4.0;
  adam.step(theta, g, 0.1);
  CHECK(theta[0] == Approx(1.0 - 0.1 * 0.5 / (0.5 + 1e-8)).margin(test::kAlgebraAbs));
  CHECK(theta[1] == Approx(-2.0 + 0.1 * 4.0 / (4.0 + 1e-8)).margin(test::kAlgebraAbs));
  // Second step with the same gradient: m̂ = g and v̂ = g² again.
  adam.step(theta, g, 0.1);
  CHECK(theta[0] == Approx(1.0 - 0.2 * 0.5 / (0.5 + 1e-8)).margin(test::kAlgebraAbs));
}

TEST_CASE("Global-norm gradient clipping", "[learning][optim]") {
  Vector a(2), b(1);
  a << 3.0, 0.0;
  b << 4.0;  // joint norm 5
  const double n = clip_grad_norm({&a, &b}, 1.0);
  CHECK(n == Approx(5.0));
  CHECK(std::sqrt(a.squaredNorm() + b.squaredNorm()) == Approx(1.0).epsilon(1e-6));
  CHECK(a[0] / b[0] == Approx(0.75));
  Vector c(1);
  c << 0.5;
  clip_grad_norm({&c}, 1.0);
  CHECK(c[0] == 0.5);  // under the limit: untouched
}
