#pragma once
// Dense feed-forward networks with batched forward and backward passes (column-major
// batches: one sample per column), built from a small description so that Pendulum can
// use a plain MLP and Fizzy the paper's two-branch network (Appendix A-2):
//
//   state features x[0..10) -> 256 -> 128 ┐
//   goal vector    x[10..12) -> 32 -> 32  ┴ concat (160) -> 128 -> output
//
// Const model, mutable data: a Network holds the description and one flat parameter
// vector (what Adam, clipping, Polyak averaging and the policy file see); every pass
// works in a caller-owned NetworkWorkspace, preallocated for a batch size, so a pass
// allocates nothing per sample.
//
// Dense layer l: z_l = W_l a_{l-1} + b_l, a_l = f(z_l) (hidden: f = tanh or ReLU; output:
// identity). Backward: g_z = g_a ⊙ f'(z), dW = g_z a_{l-1}ᵀ, db = Σ_cols g_z,
// g_{a,l-1} = W_lᵀ g_z.
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "common/field_list.hpp"
#include "common/random.hpp"

namespace fizzy::learning {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

// Resizes m to rows x cols only when its shape differs (scratch buffers reused across
// calls keep their allocation).
template <class M>
void ensure_shape(M& m, Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() != rows || m.cols() != cols) m.resize(rows, cols);
}

enum class Activation { kTanh, kRelu };
std::string activation_name(Activation a);
Activation parse_activation(const std::string& name);  // InputError if unknown

struct NetworkSpec {
  // A branch reads the listed input rows (in order) through its hidden layers.
  struct Branch {
    std::vector<int> inputs;
    std::vector<int> hidden;
  };
  int input_dim = 0;
  std::vector<Branch> branches;  // outputs are concatenated in this order
  std::vector<int> trunk;        // hidden layers after the concatenation
  int output_dim = 0;
  Activation activation = Activation::kTanh;

  // One branch over all inputs: an ordinary MLP.
  static NetworkSpec Mlp(int input_dim, const std::vector<int>& hidden, int output_dim,
                         Activation activation);
  // The paper's network. Inputs are [obs (obs_dim); extra (extra_dim)], the last
  // `goal_dim` obs numbers are the goal; the extra inputs (SAC's action for Q) join the
  // state branch. Sizes as Appendix A-2.
  static NetworkSpec TwoBranch(int obs_dim, int goal_dim, int extra_dim, int output_dim,
                               Activation activation = Activation::kTanh);

  bool IsValid(std::string* why = nullptr) const;
  nlohmann::json ToJson() const;
  static NetworkSpec FromJson(const nlohmann::json& j, const std::string& where);
};

class Network;

// Arithmetic of a pass. Learners train in float32 (as PyTorch/SB3 do: the matrix products
// run through OpenBLAS sgemm at ~8x the double Eigen speed on this machine, and tanh is
// vectorized only for float); parameters, gradients and Adam stay double. float64 is the
// reference the gradient checks and the deterministic policy use.
enum class Precision { kFloat64, kFloat32 };

// Buffers of one pass in scalar type S.
template <class S>
struct PassBuffers {
  using Mat = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Vec = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  std::vector<Mat> branch_in;       // gathered inputs per branch (|inputs| x B)
  std::vector<Mat> act;             // a_l per layer (out_l x B)
  Mat concat;                       // concatenated branch outputs (sum x B)
  std::vector<Mat> grad_act;        // dL/da_l, then dL/dz_l in place (out_l x B)
  Mat grad_concat;                  // dL/d concat
  std::vector<Mat> grad_branch_in;
  // float32 only: rounded copy of the parameters (valid while stamp == the network's)
  // and the pass's parameter gradient before it is added to the double one.
  Vec weights;
  std::uint64_t stamp = 0;
  Vec grad;
};

// Per-pass buffers: layer outputs, gathered branch inputs, gradients. Sized by resize();
// a pass with the same batch size reuses them. `precision` selects the arithmetic.
struct NetworkWorkspace {
  NetworkWorkspace() = default;
  explicit NetworkWorkspace(Precision p) : precision(p) {}

  Precision precision = Precision::kFloat64;
  Eigen::Index batch = -1;
  PassBuffers<double> d;
  PassBuffers<float> f;
  Matrix out;  // float32: the last forward pass's output, converted to double

  void resize(const Network& net, Eigen::Index batch_size);
  // The last forward pass's output (output_dim x B).
  const Matrix& output() const { return precision == Precision::kFloat64 ? d.act.back() : out; }
};

class Network {
 public:
  Network() = default;
  explicit Network(const NetworkSpec& spec);  // throws InputError if !spec.IsValid

  const NetworkSpec& spec() const { return spec_; }
  int input_dim() const { return spec_.input_dim; }
  int output_dim() const { return spec_.output_dim; }
  Eigen::Index num_params() const { return params_.size(); }
  const Vector& params() const { return params_; }
  // Mutable access marks the parameters changed (float32 workspaces re-round them on their
  // next pass), so write through the reference before the next forward().
  Vector& params() {
    touch();
    return params_;
  }
  void set_params(const Vector& p);  // size-checked

  // Orthogonal weights (gain `hidden_gain` for hidden layers, `output_gain` for the
  // output layer), zero biases: SB3's PPO initialization.
  void init_orthogonal(Rng& rng, double hidden_gain, double output_gain);
  // W, b ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)): PyTorch's nn.Linear default (SB3's SAC).
  void init_uniform_fan_in(Rng& rng);

  // x: input_dim x B. Result in ws.output().
  void forward(const Eigen::Ref<const Matrix>& x, NetworkWorkspace& ws) const;
  // After forward() on the same ws: back-propagates grad_out (output_dim x B).
  // Adds dL/dparams to *grad (size num_params) if grad is given; writes dL/dx to *grad_x
  // (input_dim x B) if given.
  void backward(const Eigen::Ref<const Matrix>& grad_out, NetworkWorkspace& ws, Vector* grad,
                Matrix* grad_x) const;

  struct Layer {
    int in = 0, out = 0;
    Eigen::Index w_offset = 0, b_offset = 0;
    bool hidden = true;  // activated
  };
  const std::vector<Layer>& layers() const { return layers_; }

 private:
  friend struct NetworkWorkspace;
  void touch();  // new parameter stamp (globally unique)
  template <class S>
  void forward_impl(const Eigen::Ref<const Matrix>& x, PassBuffers<S>& ws, const S* w) const;
  template <class S>
  void backward_impl(PassBuffers<S>& ws, const S* w, Eigen::Index batch, S* grad_w,
                     bool accumulate, Matrix* grad_x) const;

  NetworkSpec spec_;
  std::vector<Layer> layers_;
  std::vector<std::vector<int>> branch_layers_;  // layer indices per branch
  std::vector<int> branch_out_;                  // output size per branch
  std::vector<int> trunk_layers_;                // trunk layers, output layer last
  int concat_dim_ = 0;
  Vector params_;
  std::uint64_t stamp_ = 0;  // identifies the parameter values (copies share it)
};

}  // namespace fizzy::learning

namespace fizzy::learning {

// Which network a learner builds for its actor and critic(s).
struct ArchitectureOptions {
  std::string kind = "two_branch";  // "two_branch" (paper) or "mlp"
  std::vector<int> hidden = {64, 64};  // mlp only
  std::string activation = "tanh";
  int goal_dim = 2;                    // two_branch: last goal_dim obs numbers are the goal
  std::string precision = "float32";   // arithmetic of training passes: float32 or float64

  bool IsValid(std::string* why = nullptr) const;
  // The JSON fields, once (common/field_list.hpp): ToJson writes them, FromJson reads them.
  static constexpr auto Fields() {
    using F = ArchitectureOptions;
    using json_fields::field;
    return std::tuple{field("kind", &F::kind), field("hidden", &F::hidden), field("activation", &F::activation),
                      field("goal_dim", &F::goal_dim), field("precision", &F::precision)};
  }
  nlohmann::json ToJson() const;
  // Fields of `j` over the defaults, then IsValid; InputError naming where.key.
  static ArchitectureOptions FromJson(const nlohmann::json& j, const std::string& where);
  // Inputs [obs (obs_dim); extra (extra_dim)], output output_dim.
  NetworkSpec Spec(int obs_dim, int extra_dim, int output_dim) const;
  Precision pass_precision() const {
    return precision == "float64" ? Precision::kFloat64 : Precision::kFloat32;
  }
};

}  // namespace fizzy::learning
