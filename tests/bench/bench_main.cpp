// wirefit-bench: think throughput and act latency of the learning core.
//
//   wirefit-bench                 Google Benchmark suite (per-stage timings)
//   wirefit-bench --json          the contract figures as one JSON object:
//     {"think_per_second":{"boat":…,"hydra4x4":…},
//      "lockstep":{"ratio":…, …}   (a whole boat run in lockstep against its replays' think time),
//      "act_latency_ns":{"boat":{"p50":…,"p99":…},"hydra4x4":{…}}, …}
//
// Networks: boat = 7 inputs, 10 hidden, 9 wires, 2 actions (§3.4, §4.4 defaults);
// hydra4x4 = 16 inputs (angle and velocity of 4 joints, pixel error and
// velocity of 4 image axes, Fig 7.6), 20 hidden, 9 wires, 4 actions.
#include <benchmark/benchmark.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <time.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <vector>

#include "wirefit/common/fast_tanh.hpp"
#include "wirefit/common/statistics.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/think_engine.hpp"
#include "wirefit/common/threaded_learner.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/sim/boat_protocol.hpp"
#include "wirefit/sim/controllers.hpp"
#include "wirefit/proto/snapshot.hpp"
#include "transport_bench.hpp"

namespace wirefit {
namespace {

struct Task {
  const char* name;
  int state_size;
  int action_size;
  int hidden;
};
constexpr Task kBoat{"boat", 7, 2, 10};
constexpr Task kHydra{"hydra4x4", 16, 4, 20};

std::unique_ptr<Learner> make_learner(const Task& task, std::size_t experiences, bool fast_tanh = true) {
  LearnerParameters p;
  p.hidden = task.hidden;
  p.fast_tanh = fast_tanh;
  auto l = std::make_unique<Learner>(task.state_size, task.action_size, p);
  Rng rng(99);
  std::vector<double> s(task.state_size), a(task.action_size), n(task.state_size);
  for (std::size_t i = 0; i < experiences; ++i) {
    for (auto& v : s) v = rng.uniform(-1, 1);
    for (auto& v : a) v = rng.uniform(-1, 1);
    for (auto& v : n) v = rng.uniform(-1, 1);
    l->learn({s, a, n, -rng.uniform(), i % 50 == 0});
  }
  return l;
}

/// This thread's CPU time, in seconds: what a shared machine's load does not inflate.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// Replays per second of `replays` replays: per second of this thread's CPU
/// time, and in `wall_rate` per wall-clock second (which on a loaded
/// machine measures the load as well).
double think_rate(const Task& task, int replays, double* wall_rate = nullptr) {
  auto l = make_learner(task, 10000);
  l->think(1000);  // warm caches
  const auto start = std::chrono::steady_clock::now();
  const double cpu_start = thread_cpu_seconds();
  l->think(replays);
  const double cpu = thread_cpu_seconds() - cpu_start;
  const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
  if (wall_rate != nullptr) *wall_rate = replays / elapsed.count();
  return replays / cpu;
}

// ---- The modern learner's batched kernel ------------------------------------

/// A network the modern learner trains: its inputs and actions, its hidden
/// layers, and whether its values are action-conditioned (Q3C's critic).
struct ModernTask {
  const char* name;
  int state_size, action_size, hidden, hidden2;
  bool conditioned = false;
};
constexpr ModernTask kModernBoat{"boat_10", 7, 2, 10, 0};  // the boat's network (one layer of 10)
constexpr ModernTask kModern64{"pendulum_64_64", 3, 1, 64, 64};
constexpr ModernTask kModern256{"pendulum_256_256", 3, 1, 256, 256};
constexpr ModernTask kReacher64{"reacher_64_64", 8, 2, 64, 64};
constexpr ModernTask kReacherConditioned{"reacher_64_64_conditioned", 8, 2, 64, 64, true};

std::unique_ptr<Learner> make_modern(const ModernTask& task) {
  LearnerParameters p = modern_parameters();
  p.hidden = task.hidden;
  p.modern.hidden2 = task.hidden2;
  p.modern.conditioned = task.conditioned;  // the defaults' diversity and ascent either way
  p.scaling.mode = ScalingMode::none;
  auto l = std::make_unique<Learner>(task.state_size, task.action_size, p);
  Rng rng(99);
  std::vector<double> s(task.state_size), a(task.action_size), n(task.state_size);
  for (int i = 0; i < 10000; ++i) {
    for (auto& v : s) v = rng.uniform(-1, 1);
    for (auto& v : a) v = rng.uniform(-1, 1);
    for (auto& v : n) v = rng.uniform(-1, 1);
    l->learn({s, a, n, -rng.uniform(), i % 200 == 199});
  }
  return l;
}

/// The core's fp32 peak: 12 independent chains of fused multiply-adds on
/// vectors of 16 floats (AVX-512 with -march=native), GFLOP/s of CPU time.
double fp32_peak_gflops(double seconds = 0.2) {
  using V = float __attribute__((vector_size(64)));
  constexpr int kChains = 12;
  V acc[kChains], x, y;
  for (int j = 0; j < 16; ++j) {
    x[j] = 1.0f + 1e-7f * static_cast<float>(j);
    y[j] = 0.9999999f;
  }
  for (int c = 0; c < kChains; ++c) acc[c] = x * static_cast<float>(c + 1);
  long iterations = 0;
  const double start = thread_cpu_seconds();
  double elapsed = 0.0;
  while (elapsed < seconds) {
    for (int i = 0; i < 100000; ++i) {
      for (int c = 0; c < kChains; ++c) acc[c] = acc[c] * y + x;  // one FMA per lane
    }
    iterations += 100000;
    elapsed = thread_cpu_seconds() - start;
  }
  float sink = 0.0f;
  for (int c = 0; c < kChains; ++c) sink += acc[c][0];
  benchmark::DoNotOptimize(sink);
  return 2.0 * 16 * kChains * static_cast<double>(iterations) / elapsed * 1e-9;
}

/// Updates per second of CPU time of the modern learner on `task`.
double modern_update_rate(const ModernTask& task, int updates) {
  auto l = make_modern(task);
  const int batch = l->parameters().modern.batch;
  l->think(batch * 20);  // warm caches
  const double start = thread_cpu_seconds();
  l->think(batch * updates);
  return updates / (thread_cpu_seconds() - start);
}

/// One boat run of the §4.2 protocol (`targets` targets) in lockstep, as
/// `wirefit-sim boat` runs it: wall seconds and replays done.
std::pair<double, std::uint64_t> lockstep_boat_run(int targets, std::uint64_t seed) {
  LearnerParameters p;
  p.seed = seed;
  sim::LearnerController learner(sim::BoatTask::kStateSize, 2, p);
  sim::BoatProtocol protocol;
  protocol.targets = targets;
  protocol.score_to = targets;
  protocol.score_from = std::max(1, targets - 4);
  const auto start = std::chrono::steady_clock::now();
  sim::run_boat_protocol(learner, protocol, seed);
  const std::chrono::duration<double> elapsed = std::chrono::steady_clock::now() - start;
  return {elapsed.count(), learner.client().stats().replays};
}

struct Percentiles {
  double p50, p99, p999, max;
};

Percentiles act_latency(const Task& task, int acts) {
  auto l = make_learner(task, 100);
  Rng rng(5);
  std::vector<std::vector<double>> states(1024, std::vector<double>(task.state_size));
  for (auto& s : states)
    for (auto& v : s) v = rng.uniform(-1, 1);
  std::vector<double> a(task.action_size);
  std::vector<double> ns(static_cast<std::size_t>(acts));
  for (int i = 0; i < 1000; ++i) l->act(states[i % 1024], a);
  for (int i = 0; i < acts; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    l->act(states[static_cast<std::size_t>(i) % 1024], a);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(a.data());
    ns[static_cast<std::size_t>(i)] = std::chrono::duration<double, std::nano>(t1 - t0).count();
  }
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) { return ns[static_cast<std::size_t>(q * static_cast<double>(ns.size() - 1))]; };
  return {at(0.5), at(0.99), at(0.999), ns.back()};  // NOLINT
}

double clock_overhead_ns() {
  std::vector<double> ns(10001);
  for (auto& v : ns) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto t1 = std::chrono::steady_clock::now();
    v = std::chrono::duration<double, std::nano>(t1 - t0).count();
  }
  std::sort(ns.begin(), ns.end());
  return ns[ns.size() / 2];
}

// ---- Google Benchmark suite ------------------------------------------------

void BM_Think(benchmark::State& state, Task task, bool fast) {
  auto l = make_learner(task, 10000, fast);
  for (auto _ : state) l->think(100);
  state.SetItemsProcessed(state.iterations() * 100);
}
void BM_Act(benchmark::State& state, Task task) {
  auto l = make_learner(task, 100);
  std::vector<double> s(task.state_size, 0.1), a(task.action_size);
  for (auto _ : state) {
    l->act(s, a);
    benchmark::DoNotOptimize(a.data());
  }
}
void BM_ThreadedAct(benchmark::State& state, Task task) {
  ThreadedOptions o;
  ThreadedLearner l(task.state_size, task.action_size, [&] {
    LearnerParameters p;
    p.hidden = task.hidden;
    return p;
  }(), o);
  l.start();
  std::vector<double> s(task.state_size, 0.1), a(task.action_size);
  for (auto _ : state) {
    l.act(s, a);
    l.learn({s, a, s, -0.1});
    benchmark::DoNotOptimize(a.data());
  }
  l.stop();
}
void BM_Forward(benchmark::State& state, Task task) {
  Network net({task.state_size, task.hidden, 9 * (task.action_size + 1)});
  Rng rng(1);
  net.randomize(rng, 0.5);
  NetworkWorkspace ws(net.shape());
  std::vector<double> x(task.state_size, 0.2);
  for (auto _ : state) {
    net.forward(x.data(), ws);
    benchmark::DoNotOptimize(ws.outputs.data());
  }
}
void BM_WireFitUpdate(benchmark::State& state, Task task) {
  const WireFitter f{9, task.action_size, 0.01, 1e-4};
  std::vector<double> wires(f.outputs()), moved(f.outputs()), u(task.action_size, 0.1);
  Rng rng(2);
  for (auto& w : wires) w = rng.uniform(-1, 1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        wire_fit_update(f, wires.data(), u.data(), -0.1, DerivativeMode::approximate, moved.data()));
  }
}
void BM_Tanh(benchmark::State& state, bool fast) {
  std::vector<double> v(64);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = -3.0 + 0.1 * static_cast<double>(i);
  for (auto _ : state) {
    std::vector<double> w = v;
    tanh_inplace(w.data(), static_cast<int>(w.size()), fast);
    benchmark::DoNotOptimize(w.data());
  }
  state.SetItemsProcessed(state.iterations() * 64);
}

// A short boat run in lockstep (5 targets, 1,000 steps, 200,000 replays):
// thinking plus the act/think handoff; compare with BM_Think/boat_fast_tanh.
void BM_BoatLockstep(benchmark::State& state) {
  std::uint64_t replays = 0;
  for (auto _ : state) replays += lockstep_boat_run(5, 1).second;
  state.SetItemsProcessed(static_cast<std::int64_t>(replays));
}
BENCHMARK(BM_BoatLockstep)->Unit(benchmark::kMillisecond);

// What a think server's quality figure costs per experience stored
// (ThinkOptions::score_fresh: two forward passes before train_newest): the
// engine stores and trains on each experience once and replays nothing, so
// the scoring is all the difference. Compare with BM_Think (a replay), of
// which the thesis's boat owes 200 per experience.
void BM_EngineStore(benchmark::State& state, Task task, bool score_fresh) {
  LearnerParameters p;
  p.hidden = task.hidden;
  p.divergence.mode = DivergenceMode::off;
  ThinkOptions o;
  o.thinks_per_experience = 0;
  o.score_fresh = score_fresh;
  ThinkEngine engine(task.state_size, task.action_size, p, o, 64);
  Rng rng(99);
  std::vector<std::vector<double>> states(1025, std::vector<double>(task.state_size));
  for (auto& s : states)
    for (auto& v : s) v = rng.uniform(-1, 1);
  std::vector<double> a(task.action_size, 0.1);
  std::size_t i = 0;
  for (auto _ : state) {
    engine.submit({states[i % 1024], a, states[i % 1024 + 1], -0.5});
    engine.step();
    ++i;
  }
  benchmark::DoNotOptimize(engine.fresh_error());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(BM_EngineStore, boat, kBoat, false);
BENCHMARK_CAPTURE(BM_EngineStore, boat_score_fresh, kBoat, true);
BENCHMARK_CAPTURE(BM_EngineStore, hydra4x4, kHydra, false);
BENCHMARK_CAPTURE(BM_EngineStore, hydra4x4_score_fresh, kHydra, true);

// PROTOCOL.md §8: what a tag costs per datagram. A full experience batch of
// the boat (1,472-byte datagrams: 6 records of 7 states and 2 actions),
// encoded by a client and checked by a server, tagged or not; `derived`: the
// server derives the session's key from its master key for each datagram, as
// it does for a client it has no pairwise key with.
void BM_ExperienceDatagram(benchmark::State& state, bool keyed, bool derived = false) {
  const proto::Key master = proto::random_key();
  proto::Key key = proto::session_key(master, 1);
  const proto::Key* k = keyed ? &key : nullptr;
  std::vector<std::uint8_t> payload, datagram;
  proto::ExperienceBatchWriter w;
  w.begin(payload, 7, 2);
  const std::vector<double> s(7, 0.1), a(2, 0.2);
  const std::size_t per = (1472 - proto::kOverhead - proto::kTagSize - proto::kBatchHeaderSize) /
                          proto::experience_record_size(7, 2);
  for (std::size_t i = 0; i < per; ++i) w.add({s, a, s, -0.5});
  std::uint64_t sequence = 0;
  std::vector<std::uint8_t> plain(proto::kMaxDatagram);
  for (auto _ : state) {
    proto::encode_message(proto::MessageType::experience_batch, 1, 2, sequence++, payload, datagram, k);
    proto::DatagramView v;
    if (derived) key = proto::session_key(master, 1);
    if (proto::decode_datagram(datagram, v) != proto::DecodeError::ok ||
        proto::unseal(v, k, plain) != proto::DecodeError::ok) {
      state.SkipWithError("refused");
      break;
    }
    benchmark::DoNotOptimize(v.payload.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(per));
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(datagram.size()));
}
// PROTOCOL.md §8: signing a boat snapshot on the server, verifying it on a pinned client.
void BM_SnapshotSignature(benchmark::State& state, bool verify) {
  LearnerParameters p;
  p.replay_capacity = 1;
  const std::vector<std::uint8_t> bytes = encode_snapshot(Learner(7, 2, p).snapshot());
  const proto::SigningKey key = proto::signing_key_from_seed(proto::random_key());
  const proto::Signature signature = proto::sign_snapshot(1, 2, bytes, key);
  for (auto _ : state) {
    if (verify) {
      if (!proto::snapshot_signature_valid(1, 2, bytes, signature, key.public_key)) state.SkipWithError("invalid");
    } else {
      benchmark::DoNotOptimize(proto::sign_snapshot(1, 2, bytes, key));
    }
  }
  state.SetLabel(std::to_string(bytes.size()) + " bytes");
}
BENCHMARK_CAPTURE(BM_SnapshotSignature, sign, false)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SnapshotSignature, verify, true)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_ExperienceDatagram, untagged, false);
BENCHMARK_CAPTURE(BM_ExperienceDatagram, sealed, true);
BENCHMARK_CAPTURE(BM_ExperienceDatagram, sealed_derived, true, true);
// PROTOCOL.md §8: deriving one session's key from the master (crypto_kdf, BLAKE2b).
void BM_SessionKey(benchmark::State& state) {
  const proto::Key master = proto::random_key();
  std::uint32_t session = 0;
  for (auto _ : state) benchmark::DoNotOptimize(proto::session_key(master, ++session));
}
BENCHMARK(BM_SessionKey);

BENCHMARK_CAPTURE(BM_Think, boat_fast_tanh, kBoat, true);
BENCHMARK_CAPTURE(BM_Think, boat_std_tanh, kBoat, false);
BENCHMARK_CAPTURE(BM_Think, hydra4x4_fast_tanh, kHydra, true);
BENCHMARK_CAPTURE(BM_Think, hydra4x4_std_tanh, kHydra, false);
void BM_ModernUpdate(benchmark::State& state, ModernTask task) {
  auto l = make_modern(task);
  const int batch = l->parameters().modern.batch;
  for (auto _ : state) l->think(batch);  // one minibatch update
  state.SetItemsProcessed(state.iterations() * batch);
  // Rates per second of CPU time (Google Benchmark divides kIsRate counters by it).
  state.counters["updates_per_second"] = benchmark::Counter(static_cast<double>(state.iterations()),
                                                            benchmark::Counter::kIsRate);
  state.counters["flops"] = benchmark::Counter(
      l->flops_per_update() * static_cast<double>(state.iterations()),
      benchmark::Counter::kIsRate, benchmark::Counter::kIs1000);
}
BENCHMARK_CAPTURE(BM_ModernUpdate, boat_10, kModernBoat);
BENCHMARK_CAPTURE(BM_ModernUpdate, pendulum_64_64, kModern64);
BENCHMARK_CAPTURE(BM_ModernUpdate, pendulum_256_256, kModern256);
BENCHMARK_CAPTURE(BM_ModernUpdate, reacher_64_64, kReacher64);
BENCHMARK_CAPTURE(BM_ModernUpdate, reacher_64_64_conditioned, kReacherConditioned);

void BM_Fp32Peak(benchmark::State& state) {
  double gflops = 0.0;
  for (auto _ : state) gflops = fp32_peak_gflops(0.05);
  state.counters["gflops"] = gflops;
}
BENCHMARK(BM_Fp32Peak)->Iterations(5);

BENCHMARK_CAPTURE(BM_Act, boat, kBoat);
BENCHMARK_CAPTURE(BM_Act, hydra4x4, kHydra);
BENCHMARK_CAPTURE(BM_ThreadedAct, hydra4x4_act_and_learn, kHydra);
BENCHMARK_CAPTURE(BM_Forward, boat, kBoat);
BENCHMARK_CAPTURE(BM_Forward, hydra4x4, kHydra);
BENCHMARK_CAPTURE(BM_WireFitUpdate, boat, kBoat);
BENCHMARK_CAPTURE(BM_Tanh, fast, true);
BENCHMARK_CAPTURE(BM_Tanh, std, false);

}  // namespace
}  // namespace wirefit

int main(int argc, char** argv) {
  using namespace wirefit;
  bool json = false;
  int runs = 5, replays = 2000000, acts = 200000;
  CLI::App app{"wirefit-bench: think throughput and act latency"};
  app.allow_extras();  // everything else goes to Google Benchmark
  app.add_flag("--json", json, "print the contract figures as one JSON object");
  app.add_option("--runs", runs, "independent runs; the median is reported")->check(CLI::Range(1, 100));
  app.add_option("--replays", replays, "replays per think-throughput run")->check(CLI::Range(1000, 100000000));
  app.add_option("--acts", acts, "acts timed per latency run")->check(CLI::Range(1000, 100000000));
  int lockstep_targets = 40;
  app.add_option("--lockstep-targets", lockstep_targets, "targets of each lockstep boat run (thesis 4.2: 40)")
      ->check(CLI::Range(1, 1000));
  bool transport = false;
  TransportBenchOptions t;
  app.add_flag("--transport", transport,
               "with --json: also the client/server figures on loopback (ingest, propagation, "
               "act latency with snapshots arriving)");
  bool carriers = false;
  app.add_flag("--carriers", carriers,
               "with --json: also UDP beside Cyclone DDS (ingest and propagation over each) and ddsperf for the "
               "same payload sizes (CYCLONEDDS_URI as for the tests)");
  app.add_option("--ingest-rate", t.ingest_rate, "experiences/s offered in the ingest runs")->capture_default_str();
  app.add_option("--ingest-seconds", t.ingest_seconds, "seconds per ingest run")->capture_default_str();
  app.add_option("--propagation-samples", t.propagation_samples, "snapshots timed")->capture_default_str();
  app.add_option("--loop-seconds", t.loop_seconds,
                 "with --transport: run a 15 Hz loop this long against a busy server")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  t.runs = runs;
  t.acts = acts;
  spdlog::set_default_logger(spdlog::stderr_color_mt("wirefit-bench"));  // stdout is the JSON

  if (!json) {
    std::vector<char*> rest = {argv[0]};
    auto extras = app.remaining();
    for (auto& e : extras) rest.push_back(e.data());
    int n = static_cast<int>(rest.size());
    benchmark::Initialize(&n, rest.data());
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
  }

  nlohmann::json out;
  out["runs"] = runs;
  out["clock_overhead_ns"] = clock_overhead_ns();
  for (const Task* task : {&kBoat, &kHydra}) {
    std::vector<double> rates, wall_rates, p50, p99, p999, worst;
    for (int r = 0; r < runs; ++r) {
      double wall = 0.0;
      rates.push_back(think_rate(*task, replays, &wall));
      wall_rates.push_back(wall);
      const Percentiles p = act_latency(*task, acts);
      p50.push_back(p.p50);
      p99.push_back(p.p99);
      p999.push_back(p.p999);
      worst.push_back(p.max);
    }
    out["think_per_second"][task->name] = median(rates);  // per second of CPU time
    out["think_per_second_runs"][task->name] = rates;
    out["think_per_wall_second"][task->name] = median(wall_rates);
    out["act_latency_ns"][task->name] = {{"p50", median(p50)}, {"p99", median(p99)},
                                         {"p999", median(p999)}, {"max", median(worst)}};
    out["network"][task->name] = {{"inputs", task->state_size}, {"hidden", task->hidden},
                                  {"wires", 9}, {"actions", task->action_size}};
  }
  {
    // The handoff tax: a boat run's wall time against the time its replays
    // take at the think rate measured just before it, in this invocation.
    std::vector<double> ratios, seconds, rates;
    std::uint64_t replays_done = 0;
    for (int r = 0; r < runs; ++r) {
      double rate = 0.0;  // wall-clock, as the run it is compared with
      think_rate(kBoat, replays, &rate);
      const auto [wall, done] = lockstep_boat_run(lockstep_targets, static_cast<std::uint64_t>(r + 1));
      ratios.push_back(wall / (static_cast<double>(done) / rate));
      seconds.push_back(wall);
      rates.push_back(rate);
      replays_done = done;
    }
    out["lockstep"] = {{"targets", lockstep_targets}, {"replays", replays_done}, {"seconds", median(seconds)},
                       {"think_per_second", median(rates)}, {"ratio", median(ratios)}, {"ratio_runs", ratios}};
  }
  {
    // The modern learner's batched kernel against the core's fp32 peak,
    // both in CPU time, in this invocation.
    std::vector<double> peaks;
    for (int r = 0; r < runs; ++r) peaks.push_back(fp32_peak_gflops());
    const double peak = median(peaks);
    out["fp32_peak_gflops"] = peak;
    for (const ModernTask* task : {&kModernBoat, &kModern64, &kModern256, &kReacher64, &kReacherConditioned}) {
      const LearnerParameters p = modern_parameters();
      const double flops = make_modern(*task)->flops_per_update();
      std::vector<double> rates;
      const int updates = std::max(50, static_cast<int>(2e9 / flops));
      for (int r = 0; r < runs; ++r) rates.push_back(modern_update_rate(*task, std::min(updates, 20000)));
      const double rate = median(rates);
      const double gflops = rate * flops * 1e-9;
      out["modern_kernel"][task->name] = {{"updates_per_second", rate},
                                          {"samples_per_second", rate * p.modern.batch},
                                          {"gflops", gflops},
                                          {"fraction_of_fp32_peak", gflops / peak},
                                          {"batch", p.modern.batch},
                                          {"inputs", task->state_size},
                                          {"hidden", task->hidden},
                                          {"hidden2", task->hidden2},
                                          {"actions", task->action_size},
                                          {"conditioned", task->conditioned},
                                          {"wires", p.wires}};
    }
  }
  if (transport) out["transport"] = transport_figures(t);
  if (carriers) out["carriers"] = carrier_figures(t);
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
