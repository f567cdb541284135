#include "tools/pcnl-assess/study.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <random>
#include <stdexcept>
#include <thread>

namespace pcnl::assess::study {

using kin::Vec3;

namespace {

constexpr double kPerceptionNoise = 0.001;  // [m] per mode and axis, seen or felt

std::uint64_t mix(std::uint64_t x) {  // splitmix64's finaliser
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
std::uint64_t mix(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0, std::uint64_t d = 0) {
  return mix(mix(mix(mix(a) ^ b) ^ c) ^ d);
}

void toward(double& value, double target, double rate) { value += rate * (target - value); }

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument(what);
}

}  // namespace

const char* name(Group g) { return g == Group::guided ? "guided" : "unguided"; }

Operator draw_novice(const World& w, std::uint64_t seed, int id) {
  std::mt19937_64 rng(mix(seed, 0x4e6f76, static_cast<std::uint64_t>(id)));
  auto uniform = [&](double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng); };
  std::normal_distribution<double> normal(0.0, 1.0);
  Operator n;
  n.hand.bandwidth = uniform(2.0, 4.5);
  n.hand.tremor = uniform(0.0003, 0.0008);
  n.hand.tremor_hz = uniform(8.0, 12.0);
  n.hand.noise = uniform(0.00015, 0.00045);
  n.hand.drift = uniform(0.0005, 0.002);
  n.hand.compliance = uniform(0.003, 0.006);
  n.visual_gain = uniform(1.0, 2.0);
  n.visual_leak = 1.0;
  n.visual_delay = 0.15;
  n.movement_time = uniform(6.0, 9.0);
  std::vector<Vec3> line;
  for (int i = 0; i <= 200; ++i) line.push_back(w.start() + (i / 200.0) * (w.goal() - w.start()));
  const PathOffset straight = w.offset_of(line);
  const double blend = uniform(0.5, 1.0);
  const double bow[kModes] = {0.004, 0.002, 0.001};
  for (int j = 0; j < kModes; ++j) {
    const auto jj = static_cast<std::size_t>(j);
    n.knowledge.a[jj] = blend * straight.a[jj] + bow[j] * Vec3(normal(rng), normal(rng), normal(rng));
  }
  return n;
}

void learn(Operator& op, const TrialOutcome& trial, const LearningRates& k, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, kPerceptionNoise);
  auto noisy = [&](const Vec3& v) { return Vec3(v + Vec3(noise(rng), noise(rng), noise(rng))); };
  for (std::size_t j = 0; j < kModes; ++j) {
    const Vec3 e = trial.executed.a[j];
    Vec3& o = op.knowledge.a[j];
    o += k.use * (e - o) - k.kr * noisy(e);
    if (trial.guided) o += k.haptic * noisy(trial.felt.a[j]);
  }
  const Operator x = expert_operator();
  toward(op.hand.bandwidth, x.hand.bandwidth, k.motor);
  toward(op.hand.tremor, x.hand.tremor, k.motor);
  toward(op.hand.noise, x.hand.noise, k.motor);
  toward(op.hand.drift, x.hand.drift, k.motor);
  toward(op.visual_gain, x.visual_gain, k.motor);
  toward(op.movement_time, x.movement_time, k.motor);
}

StudyResult run_study(const World& w, const StudyOptions& o, const std::function<void(int, int)>& progress) {
  check(o.novices >= 2 && o.novices <= 200 && o.novices % 2 == 0, "novices: expected an even number from 2 to 200");
  check(o.trials >= 1 && o.trials <= 50, "trials: expected 1 to 50");
  for (double r : {o.rates.kr, o.rates.haptic, o.rates.use, o.rates.motor})
    check(r >= 0 && r <= 1, "rates: expected 0 to 1 each");
  check(o.threads >= 0 && o.threads <= 256, "threads: expected 0 to 256");

  StudyResult res;
  res.options = o;
  std::vector<int> order(static_cast<std::size_t>(o.novices));
  for (int i = 0; i < o.novices; ++i) order[static_cast<std::size_t>(i)] = i;
  std::mt19937_64 split(mix(o.seed, 0x53706c6974));
  std::shuffle(order.begin(), order.end(), split);
  res.participants.resize(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    Participant& p = res.participants[static_cast<std::size_t>(order[i])];
    p.id = order[i];
    p.group = i < order.size() / 2 ? Group::guided : Group::unguided;
  }
  // The example trials kept for the plot: the lowest id of each group, first and retention trial.
  int example[2] = {-1, -1};
  for (const Participant& p : res.participants) {
    int& e = example[p.group == Group::guided ? 0 : 1];
    if (e < 0) e = p.id;
  }

  const auto t0 = std::chrono::steady_clock::now();
  const int total = o.novices * (o.trials + 1);
  std::atomic<int> next{0};
  std::mutex mu;
  int done = 0;
  auto worker = [&] {
    for (int i = next++; i < o.novices; i = next++) {
      Participant& p = res.participants[static_cast<std::size_t>(i)];
      p.initial = draw_novice(w, o.seed, p.id);
      Operator op = p.initial;
      const bool keep = p.id == example[0] || p.id == example[1];
      for (int k = 0; k <= o.trials; ++k) {
        const bool guided = p.group == Group::guided && k < o.trials;
        const int keep_every = keep && (k == 0 || k == o.trials) ? 10 : 0;
        p.trials.push_back(
            run_trial(w, op, guided, mix(o.seed, static_cast<std::uint64_t>(p.id), static_cast<std::uint64_t>(k)), keep_every));
        if (k < o.trials)
          learn(op, p.trials.back(), o.rates, mix(o.seed, static_cast<std::uint64_t>(p.id), static_cast<std::uint64_t>(k), 0x4c));
        if (progress) {
          const std::lock_guard<std::mutex> lock(mu);
          progress(++done, total);
        }
      }
    }
  };
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const int n = std::min(o.novices, o.threads > 0 ? o.threads : static_cast<int>(hw));
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

const std::vector<Column>& columns() {
  static const std::vector<Column> c = {
      {"completion_s", "completion s", 2, 1.0, [](const TrialMetrics& m) { return m.completion_time; }},
      {"path_dev_mean_m", "path dev mm", 2, 1e3, [](const TrialMetrics& m) { return m.path_deviation.mean; }},
      {"rcm_rms_m", "RCM RMS um", 1, 1e6, [](const TrialMetrics& m) { return m.rcm_deviation.rms; }},
      {"target_error_m", "target err mm", 2, 1e3, [](const TrialMetrics& m) { return m.target_error; }},
      {"log_dlj", "log DLJ", 2, 1.0, [](const TrialMetrics& m) { return m.log_dimensionless_jerk; }},
      {"mean_force_n", "force N", 3, 1.0, [](const TrialMetrics& m) { return m.mean_force; }},
  };
  return c;
}

std::vector<double> values(const StudyResult& r, Group g, int index, const Column& c) {
  std::vector<double> v;
  for (const Participant& p : r.participants) {
    if (p.group == g && index >= 0 && index < static_cast<int>(p.trials.size()))
      v.push_back(c.get(p.trials[static_cast<std::size_t>(index)].metrics));
  }
  return v;
}

}  // namespace pcnl::assess::study
