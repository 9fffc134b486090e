// A callgrind and CPU driver (not a test, not part of `fizzy bench`): a 16-env Fizzy VecEnv
// under random actions, as `fizzy bench --only lanes` times it, in SIMD lanes or one env at
// a time.
//   vec_env_driver lanes|one [design=original] [rolling|hybrid] [repeats=3] [ticks=400]
//   valgrind --tool=callgrind build/bench/vec_env_driver lanes   (VecEnv::step inclusive)
// prints a hash of every tick's observations, rewards, dones and final observations (to
// compare two builds, or the two paths, bit for bit) and the best process CPU time of a repeat.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "common/random.hpp"
#include "learning/fizzy_env.hpp"
#include "learning/thread_pool.hpp"
#include "learning/vec_env.hpp"

namespace {
double cpu_ms() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec * 1e3 + t.tv_nsec * 1e-6;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace fizzy;
  if (argc < 2 || (std::strcmp(argv[1], "lanes") != 0 && std::strcmp(argv[1], "one") != 0)) {
    std::fprintf(stderr, "usage: vec_env_driver lanes|one [design] [rolling|hybrid] [repeats] [ticks]\n");
    return 2;
  }
  const bool lanes = std::strcmp(argv[1], "lanes") == 0;
  const Model model(preset_design(argc > 2 ? argv[2] : "original"));
  const ContactModel contact = parse_contact_model(argc > 3 ? argv[3] : "rolling");
  const int repeats = argc > 4 ? std::atoi(argv[4]) : 3;
  const int ticks = argc > 5 ? std::atoi(argv[5]) : 400;
  constexpr int kEnvs = 16;
  learning::ThreadPool pool(1);
  std::vector<std::unique_ptr<learning::Env>> envs;
  for (int i = 0; i < kEnvs; ++i) envs.push_back(std::make_unique<learning::FizzyEnv>(model, TaskOptions{}, contact));
  learning::VecEnv v(std::move(envs), 1, pool);
  v.set_lanes(lanes);
  v.reset();
  Rng rng(1);
  Eigen::MatrixXd a(1, kEnvs);
  unsigned long long hash = 1469598103934665603ull;  // FNV-1a over the bytes
  auto mix = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t k = 0; k < n; ++k) hash = (hash ^ b[k]) * 1099511628211ull;
  };
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = cpu_ms();
    for (int t = 0; t < ticks; ++t) {
      for (int i = 0; i < kEnvs; ++i) a(0, i) = rng.uniform(-1.0, 1.0);
      v.step(a);
      mix(v.obs().data(), sizeof(double) * v.obs().size());
      mix(v.rewards().data(), sizeof(double) * kEnvs);
      mix(v.dones().data(), kEnvs);
      mix(v.terminated().data(), kEnvs);
      for (int i = 0; i < kEnvs; ++i) {
        if (v.dones()[i]) mix(v.final_obs().col(i).data(), sizeof(double) * v.obs_dim());
      }
    }
    best = std::min(best, cpu_ms() - c0);
  }
  std::printf("%s hash %016llx best CPU %.3f ms per %d ticks (%.0f env steps/s)\n", argv[1], hash, best, ticks,
              kEnvs * ticks / (best * 1e-3));
  return 0;
}
