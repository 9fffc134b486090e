#include "learning/network.hpp"

#include <atomic>
#include <cmath>
#include <type_traits>

#include <cblas.h>

#include <Eigen/QR>

#include "common/checks.hpp"
#include "common/error.hpp"
#include "common/json_fields.hpp"

namespace fizzy::learning {

namespace {

std::vector<int> int_array(const nlohmann::json& j, const std::string& name) {
  if (!j.is_array()) throw InputError("'" + name + "' must be an array of integers");
  std::vector<int> out;
  for (const auto& v : j) {
    if (!v.is_number_integer()) throw InputError("'" + name + "' must be an array of integers");
    out.push_back(v.get<int>());
  }
  return out;
}

}  // namespace

std::string activation_name(Activation a) { return a == Activation::kTanh ? "tanh" : "relu"; }

Activation parse_activation(const std::string& name) {
  if (name == "tanh") return Activation::kTanh;
  if (name == "relu") return Activation::kRelu;
  throw InputError("activation '" + name + "' is unknown (allowed: tanh, relu)");
}

NetworkSpec NetworkSpec::Mlp(int input_dim, const std::vector<int>& hidden, int output_dim,
                             Activation activation) {
  NetworkSpec s;
  s.input_dim = input_dim;
  Branch b;
  for (int i = 0; i < input_dim; ++i) b.inputs.push_back(i);
  b.hidden = hidden;
  s.branches.push_back(b);
  s.output_dim = output_dim;
  s.activation = activation;
  return s;
}

NetworkSpec NetworkSpec::TwoBranch(int obs_dim, int goal_dim, int extra_dim, int output_dim,
                                   Activation activation) {
  NetworkSpec s;
  s.input_dim = obs_dim + extra_dim;
  Branch state, goal;
  for (int i = 0; i < obs_dim - goal_dim; ++i) state.inputs.push_back(i);
  for (int i = obs_dim; i < obs_dim + extra_dim; ++i) state.inputs.push_back(i);
  for (int i = obs_dim - goal_dim; i < obs_dim; ++i) goal.inputs.push_back(i);
  state.hidden = {256, 128};
  goal.hidden = {32, 32};
  s.branches = {state, goal};
  s.trunk = {128};
  s.output_dim = output_dim;
  s.activation = activation;
  return s;
}

bool NetworkSpec::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (input_dim < 1) return fail("input_dim must be >= 1");
  if (output_dim < 1) return fail("output_dim must be >= 1");
  if (branches.empty()) return fail("at least one branch is needed");
  for (const auto& b : branches) {
    if (b.inputs.empty()) return fail("a branch must read at least one input");
    for (int i : b.inputs) {
      if (i < 0 || i >= input_dim) return fail("branch input index out of [0, input_dim)");
    }
    for (int h : b.hidden) {
      if (h < 1) return fail("hidden layer sizes must be >= 1");
    }
  }
  for (int h : trunk) {
    if (h < 1) return fail("hidden layer sizes must be >= 1");
  }
  return true;
}

nlohmann::json NetworkSpec::ToJson() const {
  nlohmann::json j;
  j["input_dim"] = input_dim;
  j["output_dim"] = output_dim;
  j["activation"] = activation_name(activation);
  j["trunk"] = trunk;
  j["branches"] = nlohmann::json::array();
  for (const auto& b : branches) j["branches"].push_back({{"inputs", b.inputs}, {"hidden", b.hidden}});
  return j;
}

NetworkSpec NetworkSpec::FromJson(const nlohmann::json& j, const std::string& where) {
  using namespace json_fields;
  check_keys(j, where, {"input_dim", "output_dim", "activation", "trunk", "branches"});
  NetworkSpec s;
  s.input_dim = static_cast<int>(number(j, where, "input_dim"));
  s.output_dim = static_cast<int>(number(j, where, "output_dim"));
  s.activation = parse_activation(string(j, where, "activation"));
  if (!j.contains("trunk") || !j.contains("branches")) {
    throw InputError("'" + where + "' needs 'trunk' and 'branches'");
  }
  s.trunk = int_array(j.at("trunk"), join(where, "trunk"));
  const auto& bs = j.at("branches");
  if (!bs.is_array()) throw InputError("'" + join(where, "branches") + "' must be an array");
  for (std::size_t i = 0; i < bs.size(); ++i) {
    const std::string w = join(where, "branches[" + std::to_string(i) + "]");
    check_keys(bs[i], w, {"inputs", "hidden"});
    Branch b;
    b.inputs = int_array(bs[i].at("inputs"), join(w, "inputs"));
    b.hidden = int_array(bs[i].at("hidden"), join(w, "hidden"));
    s.branches.push_back(b);
  }
  std::string why;
  if (!s.IsValid(&why)) throw InputError("'" + where + "': " + why);
  return s;
}

Network::Network(const NetworkSpec& spec) : spec_(spec) {
  std::string why;
  if (!spec.IsValid(&why)) throw InputError("network: " + why);
  Eigen::Index offset = 0;
  auto add_layer = [&](int in, int out, bool hidden) {
    Layer l;
    l.in = in;
    l.out = out;
    l.hidden = hidden;
    l.w_offset = offset;
    offset += static_cast<Eigen::Index>(in) * out;
    l.b_offset = offset;
    offset += out;
    layers_.push_back(l);
    return static_cast<int>(layers_.size()) - 1;
  };
  for (const auto& b : spec.branches) {
    int in = static_cast<int>(b.inputs.size());
    std::vector<int> ls;
    for (int h : b.hidden) {
      ls.push_back(add_layer(in, h, true));
      in = h;
    }
    branch_layers_.push_back(ls);
    branch_out_.push_back(in);
    concat_dim_ += in;
  }
  int in = concat_dim_;
  for (int h : spec.trunk) {
    trunk_layers_.push_back(add_layer(in, h, true));
    in = h;
  }
  trunk_layers_.push_back(add_layer(in, spec.output_dim, false));
  params_ = Vector::Zero(offset);
  touch();
}

void Network::set_params(const Vector& p) {
  if (p.size() != params_.size()) {
    throw InputError("network parameters: expected " + std::to_string(params_.size()) +
                     " numbers, got " + std::to_string(p.size()));
  }
  params_ = p;
  touch();
}

void Network::init_orthogonal(Rng& rng, double hidden_gain, double output_gain) {
  touch();
  for (const Layer& l : layers_) {
    // Q of the QR of a Gaussian matrix (sign-fixed by diag(R)) is Haar-orthogonal.
    const int rows = std::max(l.out, l.in), cols = std::min(l.out, l.in);
    Matrix a(rows, cols);
    for (Eigen::Index c = 0; c < cols; ++c) {
      for (Eigen::Index r = 0; r < rows; ++r) a(r, c) = rng.normal();
    }
    Eigen::HouseholderQR<Matrix> qr(a);
    Matrix q = qr.householderQ() * Matrix::Identity(rows, cols);
    const Matrix rmat = qr.matrixQR().topRows(cols).triangularView<Eigen::Upper>();
    for (Eigen::Index c = 0; c < cols; ++c) {
      if (rmat(c, c) < 0) q.col(c) *= -1.0;
    }
    const double gain = l.hidden ? hidden_gain : output_gain;
    Eigen::Map<Matrix> w(params_.data() + l.w_offset, l.out, l.in);
    if (l.out >= l.in) {
      w = gain * q;
    } else {
      w = gain * q.transpose();
    }
    params_.segment(l.b_offset, l.out).setZero();
  }
}

void Network::init_uniform_fan_in(Rng& rng) {
  touch();
  for (const Layer& l : layers_) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(l.in));
    for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(l.in) * l.out + l.out; ++i) {
      params_[l.w_offset + i] = rng.uniform(-bound, bound);
    }
  }
}

namespace {

template <class S>
using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;

// OpenBLAS computes every product on the calling thread: a product then does not depend
// on a thread count, and the callers' own pools (environments, evaluation trials) are not
// oversubscribed. Calls from several threads at once are safe in this variant.
void single_threaded_blas() {
  static const bool once = [] {
    openblas_set_num_threads(1);
    return true;
  }();
  (void)once;
}

// C = op(A) op(B) + beta C, column-major, through OpenBLAS (runtime-dispatched AVX2/FMA
// kernels): sgemm for float, dgemm for double.
template <class S>
void gemm(bool ta, bool tb, Eigen::Index m, Eigen::Index n, Eigen::Index k, const S* a,
          Eigen::Index lda, const S* b, Eigen::Index ldb, S beta, S* c, Eigen::Index ldc) {
  single_threaded_blas();
  const auto op = [](bool t) { return t ? CblasTrans : CblasNoTrans; };
  const auto i = [](Eigen::Index x) { return static_cast<blasint>(x); };
  if constexpr (std::is_same_v<S, float>) {
    cblas_sgemm(CblasColMajor, op(ta), op(tb), i(m), i(n), i(k), 1.0f, a, i(lda), b, i(ldb), beta,
                c, i(ldc));
  } else {
    cblas_dgemm(CblasColMajor, op(ta), op(tb), i(m), i(n), i(k), 1.0, a, i(lda), b, i(ldb), beta,
                c, i(ldc));
  }
}

template <class S>
void resize_buffers(PassBuffers<S>& p, const std::vector<NetworkSpec::Branch>& branches,
                    const std::vector<Network::Layer>& layers, int concat_dim, Eigen::Index batch) {
  const std::size_t nb = branches.size();
  p.branch_in.resize(nb);
  p.grad_branch_in.resize(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    ensure_shape(p.branch_in[b], static_cast<Eigen::Index>(branches[b].inputs.size()), batch);
    ensure_shape(p.grad_branch_in[b], p.branch_in[b].rows(), batch);
  }
  p.act.resize(layers.size());
  p.grad_act.resize(layers.size());
  for (std::size_t l = 0; l < layers.size(); ++l) {
    ensure_shape(p.act[l], layers[l].out, batch);
    ensure_shape(p.grad_act[l], layers[l].out, batch);
  }
  ensure_shape(p.concat, concat_dim, batch);
  ensure_shape(p.grad_concat, concat_dim, batch);
}

std::atomic<std::uint64_t> g_stamp{0};

}  // namespace

void Network::touch() { stamp_ = ++g_stamp; }

void NetworkWorkspace::resize(const Network& net, Eigen::Index batch_size) {
  const bool same = batch == batch_size;
  batch = batch_size;
  if (precision == Precision::kFloat64) {
    if (same && d.act.size() == net.layers_.size()) return;
    resize_buffers(d, net.spec_.branches, net.layers_, net.concat_dim_, batch);
  } else {
    if (!(same && f.act.size() == net.layers_.size())) {
      resize_buffers(f, net.spec_.branches, net.layers_, net.concat_dim_, batch);
    }
    if (f.stamp != net.stamp_ || f.weights.size() != net.params_.size()) {
      f.weights = net.params_.cast<float>();
      f.stamp = net.stamp_;
    }
  }
}

// Dense layer l: z = W a + b (one GEMM, then the bias), a = f(z) for hidden layers.
template <class S>
void Network::forward_impl(const Eigen::Ref<const Matrix>& x, PassBuffers<S>& ws,
                           const S* w) const {
  using Mat = MatX<S>;
  const Eigen::Index B = x.cols();
  auto dense = [&](int l, const Mat& in, Mat& out) {
    const Layer& L = layers_[l];
    gemm(false, false, L.out, B, L.in, w + L.w_offset, L.out, in.data(), L.in, S(0), out.data(),
         L.out);
    out.colwise() += Eigen::Map<const Eigen::Matrix<S, Eigen::Dynamic, 1>>(w + L.b_offset, L.out);
    if (L.hidden) {
      if (spec_.activation == Activation::kTanh) {
        out = out.array().tanh();
      } else {
        out = out.cwiseMax(S(0));
      }
    }
  };
  Eigen::Index row = 0;
  for (std::size_t b = 0; b < branch_layers_.size(); ++b) {
    const auto& inputs = spec_.branches[b].inputs;
    for (std::size_t k = 0; k < inputs.size(); ++k) {
      ws.branch_in[b].row(k) = x.row(inputs[k]).template cast<S>();
    }
    const Mat* in = &ws.branch_in[b];
    for (int l : branch_layers_[b]) {
      dense(l, *in, ws.act[l]);
      in = &ws.act[l];
    }
    ws.concat.middleRows(row, branch_out_[b]) = *in;
    row += branch_out_[b];
  }
  const Mat* in = &ws.concat;
  for (int l : trunk_layers_) {
    dense(l, *in, ws.act[l]);
    in = &ws.act[l];
  }
}

void Network::forward(const Eigen::Ref<const Matrix>& x, NetworkWorkspace& ws) const {
  ws.resize(*this, x.cols());
  if (ws.precision == Precision::kFloat64) {
    forward_impl<double>(x, ws.d, params_.data());
  } else {
    forward_impl<float>(x, ws.f, ws.f.weights.data());
    ws.out = ws.f.act.back().cast<double>();
  }
}

// Backward through dense layer l: g_z = g_a ⊙ f'(z), dW (+)= g_z a_{l-1}ᵀ, db (+)= Σ_cols g_z,
// g_{a,l-1} = Wᵀ g_z. grad_w (if given) is written (accumulate = false) or added to.
// The output layer's gradient must already be in ws.grad_act.back().
template <class S>
void Network::backward_impl(PassBuffers<S>& ws, const S* w, Eigen::Index B, S* grad_w,
                            bool accumulate, Matrix* grad_x) const {
  using Mat = MatX<S>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  auto chain_backward = [&](const std::vector<int>& chain, const Mat& input, Mat* grad_input) {
    for (int k = static_cast<int>(chain.size()) - 1; k >= 0; --k) {
      const int l = chain[k];
      const Layer& L = layers_[l];
      Mat& g = ws.grad_act[l];
      if (L.hidden) {
        if (spec_.activation == Activation::kTanh) {
          g.array() *= S(1) - ws.act[l].array().square();
        } else {
          g.array() *= (ws.act[l].array() > S(0)).template cast<S>();
        }
      }
      const Mat& in = k > 0 ? ws.act[chain[k - 1]] : input;
      if (grad_w) {
        gemm(false, true, L.out, L.in, B, g.data(), L.out, in.data(), L.in,
             accumulate ? S(1) : S(0), grad_w + L.w_offset, L.out);
        Eigen::Map<Vec> db(grad_w + L.b_offset, L.out);
        if (accumulate) {
          db.noalias() += g.rowwise().sum();
        } else {
          db.noalias() = g.rowwise().sum();
        }
      }
      Mat* target = k > 0 ? &ws.grad_act[chain[k - 1]] : grad_input;
      if (target) {
        gemm(true, false, L.in, B, L.out, w + L.w_offset, L.out, g.data(), L.out, S(0),
             target->data(), L.in);
      }
    }
  };
  chain_backward(trunk_layers_, ws.concat, &ws.grad_concat);
  if (grad_x) {
    ensure_shape(*grad_x, spec_.input_dim, B);
    grad_x->setZero();
  }
  Eigen::Index row = 0;
  for (std::size_t b = 0; b < branch_layers_.size(); ++b) {
    const auto& chain = branch_layers_[b];
    Mat* gin = grad_x ? &ws.grad_branch_in[b] : nullptr;
    if (chain.empty()) {
      if (gin) *gin = ws.grad_concat.middleRows(row, branch_out_[b]);
    } else {
      ws.grad_act[chain.back()] = ws.grad_concat.middleRows(row, branch_out_[b]);
      chain_backward(chain, ws.branch_in[b], gin);
    }
    if (grad_x) {
      const auto& inputs = spec_.branches[b].inputs;
      for (std::size_t k = 0; k < inputs.size(); ++k) {
        grad_x->row(inputs[k]) += gin->row(k).template cast<double>();
      }
    }
    row += branch_out_[b];
  }
}

void Network::backward(const Eigen::Ref<const Matrix>& grad_out, NetworkWorkspace& ws,
                       Vector* grad, Matrix* grad_x) const {
  if (ws.precision == Precision::kFloat64) {
    ws.d.grad_act[trunk_layers_.back()] = grad_out;
    backward_impl<double>(ws.d, params_.data(), ws.batch, grad ? grad->data() : nullptr, true,
                          grad_x);
  } else {
    ws.f.grad_act[trunk_layers_.back()] = grad_out.cast<float>();
    if (grad) ensure_shape(ws.f.grad, params_.size(), 1);
    backward_impl<float>(ws.f, ws.f.weights.data(), ws.batch, grad ? ws.f.grad.data() : nullptr,
                         false, grad_x);
    if (grad) *grad += ws.f.grad.cast<double>();
  }
}

}  // namespace fizzy::learning

namespace fizzy::learning {

bool ArchitectureOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (kind != "two_branch" && kind != "mlp") return fail("network.kind must be two_branch or mlp");
  if (activation != "tanh" && activation != "relu") return fail("network.activation must be tanh or relu");
  for (int h : hidden) {
    if (h < 1) return fail("network.hidden sizes must be >= 1");
  }
  if (kind == "mlp") {
    // Parameters of one MLP (inputs and outputs are a few numbers, taken as 16), each held
    // as float64 and float32, with its gradient and Adam's two moments, for actor, critic
    // and SAC's second critic and targets: ~6 networks x 40 bytes per parameter. Refused
    // up front instead of std::bad_alloc inside the trainer.
    double params = 0.0, in = 16.0;
    for (int h : hidden) {
      params += in * h + h;
      in = h;
    }
    params += in * 16.0 + 16.0;
    if (const std::string m = memory_shortfall("network.hidden", params * 6.0 * 40.0); !m.empty()) return fail(m);
  }
  if (goal_dim < 1) return fail("network.goal_dim must be >= 1");
  if (precision != "float32" && precision != "float64") {
    return fail("network.precision must be float32 or float64");
  }
  return true;
}

nlohmann::json ArchitectureOptions::ToJson() const { return json_fields::fields_to_json(*this); }

ArchitectureOptions ArchitectureOptions::FromJson(const nlohmann::json& j, const std::string& where) {
  ArchitectureOptions a;
  json_fields::fields_from_json(j, where, a);
  std::string why;
  if (!a.IsValid(&why)) throw InputError(why);
  return a;
}

NetworkSpec ArchitectureOptions::Spec(int obs_dim, int extra_dim, int output_dim) const {
  const Activation act = parse_activation(activation);
  if (kind == "mlp") return NetworkSpec::Mlp(obs_dim + extra_dim, hidden, output_dim, act);
  if (goal_dim >= obs_dim) {
    throw InputError("network: two_branch needs more than goal_dim observation numbers");
  }
  return NetworkSpec::TwoBranch(obs_dim, goal_dim, extra_dim, output_dim, act);
}

}  // namespace fizzy::learning
