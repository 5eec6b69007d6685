// Transport figures of act-learn-think-C/S on loopback (docs/BENCHMARKS.md):
// server ingest, snapshot propagation latency, act latency while snapshots
// arrive, and a 15 Hz control loop against a busy server.
#include "transport_bench.hpp"

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>
#include <thread>
#include <utility>  // before Asio: Boost 1.74 uses std::exchange without it
#include <boost/asio.hpp>
#include <vector>

#include "../support/keys.hpp"
#include "wirefit/client.hpp"
#include "wirefit/common/learner.hpp"
#include "wirefit/common/random.hpp"
#include "wirefit/common/statistics.hpp"
#include "wirefit/link/link.hpp"
#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/server.hpp"
#include "wirefit/proto/snapshot.hpp"

namespace wirefit {
namespace {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;
constexpr int kState = 7, kAction = 2;  // the boat's sizes
// PROTOCOL.md §8: every datagram tagged (the default) or the --insecure mode, for the figures side by side.
bool g_keyed = true;

// What carries the datagrams (PROTOCOL.md §9), for the figures side by side.
enum class Carrier { udp, dds };

std::string udp_url(std::uint16_t port) { return "udp://127.0.0.1:" + std::to_string(port); }
std::string dds_url(const std::string& partition) { return "dds://" + partition; }
// "0/NAME", a partition of this process only.
std::string fresh_partition() {
  static int counter = 0;
  return "0/bench-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

std::uint64_t session_experiences(const server::Server& s) {
  const auto status = nlohmann::json::parse(s.status());
  std::uint64_t n = 0;
  for (const auto& session : status["sessions"]) n += session["experiences"].get<std::uint64_t>();
  return n;
}

ClientOptions client_options(const std::string& url, std::uint32_t session, int state_size = kState,
                             int action_size = kAction) {
  ClientOptions o;
  o.state_size = state_size;
  o.action_size = action_size;
  // As the figures in docs/BENCHMARKS.md were taken: the thesis's network
  // (10 hidden units), scaled online; the client's defaults (20 hidden
  // units) act as the 20-hidden networks of the act benchmarks do.
  o.parameters = LearnerParameters{};
  o.parameters.scaling.mode = ScalingMode::online;
  o.parameters.replay_capacity = 100000;
  o.servers = {url};
  if (g_keyed) {
    o.key = wirefit::testing::robot_key(session);
    o.unpinned = true;  // the fake server does not sign
  }
  o.insecure = !g_keyed;
  o.session = session;
  return o;
}

server::ServerOptions server_options() {
  server::ServerOptions so;
  if (g_keyed) so.key = wirefit::testing::test_key();
  so.insecure = !g_keyed;
  so.listen = "127.0.0.1:0";
  so.http = "";
  so.think_threads = 1;
  // As the figures in docs/BENCHMARKS.md were taken: the think thread takes
  // only what the client's and the server's I/O threads leave.
  so.think_priority = ThinkPriority::idle;
  return so;
}

// Ingest: one client's learn() at a paced rate through its queue and I/O
// thread to the server; received = what the server accepted. With `durable`,
// the server keeps a data directory (group commit, PROTOCOL.md §6) and the
// acknowledgement delay is timed: from the learn() of the last experience of
// each block of 1,024 until the client hears that the block is durable.
nlohmann::json ingest(double rate, double seconds, bool durable, Carrier carrier = Carrier::udp) {
  server::ServerOptions so = server_options();
  if (carrier == Carrier::dds) so.dds = fresh_partition();
  so.queue_capacity = 1 << 18;
  std::string data;
  if (durable) {
    char name[] = "/tmp/wirefit-bench-XXXXXX";
    data = ::mkdtemp(name) != nullptr ? name : "/tmp/wirefit-bench";
    so.data_dir = data;
  }
  server::Server server(so);
  server.start();
  ClientOptions o = client_options(carrier == Carrier::udp ? udp_url(server.udp_port()) : dds_url(so.dds), 1);
  o.queue_capacity = 1 << 16;
  o.flush_interval = std::chrono::microseconds(200);
  Client client(o);
  client.wait_for_server(std::chrono::seconds(5));
  Rng rng(5);
  std::vector<double> s(kState), a(kAction), n(kState);
  for (auto& v : s) v = rng.uniform(-1, 1);
  for (auto& v : n) v = rng.uniform(-1, 1);
  const std::uint64_t total = static_cast<std::uint64_t>(rate * seconds);
  const std::size_t blocks = static_cast<std::size_t>(total / 1024);
  std::vector<std::atomic<std::int64_t>> learned_ns(blocks + 1);  // when block b's last experience was learned
  std::vector<double> ack_ms;
  std::atomic<bool> polling{durable};
  std::thread poller([&] {
    std::size_t next = 0;
    while (polling.load() && next < blocks) {
      const std::uint64_t acked = client.stats().durable_acknowledged;
      const std::int64_t now = Clock::now().time_since_epoch().count();
      for (; next < blocks && acked >= (next + 1) * 1024; ++next) {
        const std::int64_t at = learned_ns[next].load();
        if (at > 0) ack_ms.push_back(static_cast<double>(now - at) / 1e6);
      }
      std::this_thread::sleep_for(std::chrono::microseconds(100));
    }
  });
  const auto start = Clock::now();
  for (std::uint64_t i = 0; i < total; ++i) {
    if ((i & 1023) == 0) {  // pace in blocks of 1024
      const auto due = start + std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 * static_cast<double>(i) / rate));
      while (Clock::now() < due) {
      }
    }
    a[0] = rng.uniform(-1, 1);
    a[1] = rng.uniform(-1, 1);
    client.learn({s, a, n, -0.5});
    if ((i & 1023) == 1023) learned_ns[i / 1024].store(Clock::now().time_since_epoch().count());
  }
  const double sent_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // let the last datagrams land
  polling.store(false);
  poller.join();
  const std::uint64_t received = session_experiences(server);
  const ClientStats c = client.stats();
  server.stop();
  if (durable) std::filesystem::remove_all(data);
  nlohmann::json durability = nullptr;
  if (durable) {
    durability = {{"durable_acknowledged", c.durable_acknowledged},
                  {"ack_delay_ms", {{"p50", percentile(ack_ms, 0.5)}, {"p99", percentile(ack_ms, 0.99)},
                                    {"max", percentile(ack_ms, 1.0)}, {"blocks", ack_ms.size()}}},
                  {"resent", c.experiences_resent}, {"rewinds", c.resend_rewinds}};
  }
  return {{"durable", durability},
          {"offered_per_second", static_cast<double>(total) / sent_seconds},
          {"received_per_second", static_cast<double>(received) / sent_seconds},
          {"offered", total}, {"received", received},
          {"client_queue_dropped", c.queue_dropped}, {"datagrams_sent", c.datagrams_sent},
          {"send_errors", c.send_errors},
          {"loss_fraction", 1.0 - static_cast<double>(received) / static_cast<double>(total)}};
}

// A server stand-in that sends snapshots with the codec the server uses,
// over a link (UDP or DDS, PROTOCOL.md §9), as a server does: a COOKIE for a
// HELLO without one (a DDS client finds its servers by it), then its HELLO.
class Publisher {
 public:
  Publisher(std::uint32_t session, Carrier carrier) : session_(session) {
    LearnerParameters p;
    p.replay_capacity = 1;
    snapshot_ = Learner(kState, kAction, p).snapshot();
    if (carrier == Carrier::udp) {
      link_ = link::make_udp_link(io_, "127.0.0.1", 0, 1 << 21);
      url_ = udp_url(link_->port());
    } else {
      url_ = dds_url(fresh_partition());
      link_ = link::make_dds_link(io_, url_);
    }
    link_->start(0, [this](std::span<const std::uint8_t> b, const link::Address& from, bool) { receive(b, from); },
                 [] {});
    thread_ = std::thread([this] { io_.run(); });
  }
  ~Publisher() {
    work_.reset();
    io_.stop();
    thread_.join();
    link_->stop();
  }
  const std::string& url() const { return url_; }
  // Wait (at most 5 s) until the client's HELLO was answered.
  bool handshake(const LearnerParameters& parameters) {
    parameters_ = parameters;
    const auto until = Clock::now() + std::chrono::seconds(5);
    while (!answered_.load() && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return answered_.load();
  }
  // Encode, chunk and send the next snapshot on the link's thread; returns its id, and when
  // encoding began in `started`.
  std::uint64_t publish(Clock::time_point& started) {
    std::promise<std::pair<std::uint64_t, Clock::time_point>> done;
    auto result = done.get_future();
    asio::post(io_, [&] {
      const auto t0 = Clock::now();
      snapshot_.snapshot_id = ++id_;
      snapshot_.weights[0] = static_cast<double>(id_) * 1e-9;
      const std::vector<std::uint8_t> bytes = encode_snapshot(snapshot_);
      for (const auto& chunk : proto::split_snapshot(bytes, id_, 1400)) {
        proto::encode_snapshot_chunk(chunk, payload_);
        send(proto::MessageType::snapshot_chunk, payload_);
      }
      done.set_value({id_, t0});
    });
    const auto [id, t0] = result.get();
    started = t0;
    return id;
  }
  std::uint64_t publish() {
    Clock::time_point ignored;
    return publish(ignored);
  }
  std::size_t snapshot_bytes() const { return encode_snapshot(snapshot_).size(); }

 private:
  void receive(std::span<const std::uint8_t> bytes, const link::Address& from) {
    proto::DatagramView d;
    if (proto::decode_datagram(bytes, d) != proto::DecodeError::ok || d.header.type != proto::MessageType::hello ||
        proto::unseal(d, g_keyed ? &wirefit::testing::robot_key(session_) : nullptr, plain_) != proto::DecodeError::ok) {
      return;
    }
    proto::Hello theirs;
    if (proto::decode_hello(d.payload, theirs) != proto::DecodeError::ok || theirs.role != 0) return;
    client_ = from;
    if (theirs.cookie == proto::Cookie{}) {
      std::vector<std::uint8_t> cookie;
      proto::encode_cookie({{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16}, theirs.challenge}, cookie);
      send(proto::MessageType::cookie, cookie);
      return;
    }
    proto::Hello h;
    h.state_size = kState;
    h.action_size = kAction;
    h.role = 1;
    h.parameters = parameters_;
    std::vector<std::uint8_t> payload;
    proto::encode_hello(h, payload);
    send(proto::MessageType::hello, payload);
    answered_.store(true);
  }
  void send(proto::MessageType type, const std::vector<std::uint8_t>& payload) {
    proto::encode_message(type, session_, 7, sequence_++, payload, datagram_,
                          g_keyed ? &wirefit::testing::robot_key(session_) : nullptr);
    link_->send(datagram_, client_);
  }
  asio::io_context io_;
  asio::executor_work_guard<asio::io_context::executor_type> work_ = asio::make_work_guard(io_);
  std::unique_ptr<link::Link> link_;
  std::string url_;
  std::thread thread_;
  link::Address client_;
  LearnerParameters parameters_;
  std::atomic<bool> answered_{false};
  std::uint32_t session_;
  Snapshot snapshot_;
  std::uint64_t id_ = 0, sequence_ = 0;
  std::vector<std::uint8_t> payload_, datagram_;
  std::vector<std::uint8_t> plain_ = std::vector<std::uint8_t>(proto::kMaxDatagram);
};

// Publish to swap: from the start of encoding to the client's weights being
// ready for its next act (the wait-free swap happens in that act).
nlohmann::json propagation(int samples, Carrier carrier = Carrier::udp) {
  auto publisher = std::make_unique<Publisher>(2, carrier);
  ClientOptions o = client_options(publisher->url(), 2);
  auto client = std::make_unique<Client>(o);
  if (!publisher->handshake(o.parameters)) return {{"error", "no HELLO from the client"}};
  std::vector<double> latencies;
  for (int i = 0; i < samples; ++i) {
    Clock::time_point t0;
    const std::uint64_t id = publisher->publish(t0);
    while (client->stats().snapshot_id < id && Clock::now() - t0 < std::chrono::seconds(1)) {
    }
    latencies.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const ClientStats s = client->stats();
  return {{"p50_us", percentile(latencies, 0.5)}, {"p99_us", percentile(latencies, 0.99)},
          {"max_us", percentile(latencies, 1.0)}, {"samples", samples},
          {"snapshot_bytes", publisher->snapshot_bytes()}, {"applied", s.snapshots_applied}};
}

// Act latency on a remote client, without and with snapshots arriving at `hz`.
nlohmann::json act_while_publishing(int acts, double hz) {
  auto publisher = std::make_unique<Publisher>(3, Carrier::udp);
  const ClientOptions o = client_options(publisher->url(), 3);
  Client client(o);
  if (!publisher->handshake(o.parameters)) return {{"error", "no HELLO from the client"}};
  Rng rng(8);
  std::vector<double> s(kState), a(kAction);
  // At least `acts` acts and at least 2 s, so that hundreds of snapshots land in between.
  auto measure = [&] {
    std::vector<double> ns;
    ns.reserve(static_cast<std::size_t>(acts));
    const auto until = Clock::now() + std::chrono::seconds(2);
    for (int i = 0; i < acts || Clock::now() < until; ++i) {
      for (auto& v : s) v = rng.uniform(-1, 1);
      const auto t0 = Clock::now();
      client.act(s, a);
      ns.push_back(std::chrono::duration<double, std::nano>(Clock::now() - t0).count());
    }
    return ns;
  };
  const auto quiet = measure();
  std::atomic<bool> running{true};
  std::atomic<std::uint64_t> published{0};
  std::thread feeder([&] {
    auto due = Clock::now();
    while (running) {
      due += std::chrono::microseconds(static_cast<std::int64_t>(1e6 / hz));
      std::this_thread::sleep_until(due);
      publisher->publish();
      ++published;
    }
  });
  const std::uint64_t applied_before = client.stats().snapshots_applied;
  const auto t0 = Clock::now();
  const auto busy = measure();
  const double busy_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  running = false;
  feeder.join();
  return {{"quiet", {{"p50_ns", percentile(quiet, 0.5)}, {"p99_ns", percentile(quiet, 0.99)}}},
          {"with_snapshots", {{"p50_ns", percentile(busy, 0.5)}, {"p99_ns", percentile(busy, 0.99)},
                              {"p999_ns", percentile(busy, 0.999)}}},
          {"snapshot_hz", hz}, {"acts", acts},
          {"snapshots_applied_during", client.stats().snapshots_applied - applied_before},
          {"seconds", busy_seconds}};
}

// A 15 Hz loop (HyDrA's rate) acting and learning for `seconds` against a
// server that thinks flat out on its experiences and those of a second,
// busy client. The robot's experiences have `state` and `action`
// components (the boat's, or HyDrA's 4 joints and 4 image axes, Fig 7.6).
nlohmann::json loop(double seconds, double hz, int state, int action) {
  server::Server server(server_options());
  server.start();
  Client robot(client_options(udp_url(server.udp_port()), 4, state, action));
  Client load(client_options(udp_url(server.udp_port()), 5));
  robot.wait_for_server(std::chrono::seconds(5));
  std::atomic<bool> running{true};
  std::thread loader([&] {  // ~20,000 experiences/s of background load
    Rng rng(2);
    std::vector<double> s(kState), a(kAction), n(kState);
    while (running) {
      for (int i = 0; i < 200; ++i) {
        for (auto& v : s) v = rng.uniform(-1, 1);
        for (auto& v : n) v = rng.uniform(-1, 1);
        load.learn({s, a, n, -0.1});
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  });
  Rng rng(4);
  const auto st = static_cast<std::size_t>(state), ac = static_cast<std::size_t>(action);
  std::vector<double> s(st), a(ac), n(st);
  for (auto& v : s) v = rng.uniform(-1, 1);
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / hz));
  std::vector<double> lateness_ms, step_us, act_ns;
  std::uint64_t overruns = 0, errors = 0;
  const auto start = Clock::now();
  auto due = start;
  while (Clock::now() - start < std::chrono::duration<double>(seconds)) {
    due += period;
    std::this_thread::sleep_until(due);
    const auto woke = Clock::now();
    lateness_ms.push_back(std::chrono::duration<double, std::milli>(woke - due).count());
    if (robot.act(s, a) != Status::ok) ++errors;
    const auto acted = Clock::now();
    act_ns.push_back(std::chrono::duration<double, std::nano>(acted - woke).count());
    for (auto& v : n) v = rng.uniform(-1, 1);
    robot.learn({s, a, n, -0.2});
    s = n;
    const auto done = Clock::now();
    step_us.push_back(std::chrono::duration<double, std::micro>(done - woke).count());
    if (done - due > period) ++overruns;
  }
  running = false;
  loader.join();
  const ClientStats r = robot.stats();
  const auto status = nlohmann::json::parse(server.status());
  server.stop();
  return {{"hz", hz}, {"seconds", seconds}, {"periods", lateness_ms.size()},
          {"state_size", state}, {"action_size", action},
          {"lateness_ms", {{"p50", percentile(lateness_ms, 0.5)}, {"p99", percentile(lateness_ms, 0.99)},
                           {"max", percentile(lateness_ms, 1.0)}}},
          {"step_us", {{"p50", percentile(step_us, 0.5)}, {"p99", percentile(step_us, 0.99)}}},
          {"act_ns", {{"p50", percentile(act_ns, 0.5)}, {"p99", percentile(act_ns, 0.99)}}},
          {"overruns", overruns}, {"act_errors", errors},
          {"snapshots_applied", r.snapshots_applied}, {"server_thinks", status["sessions"][0]["replays"]}};
}

// Run a command and return its standard output (empty when it cannot run).
std::string output_of(const std::string& command) {
  std::string out;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char chunk[4096];
    for (std::size_t n; (n = std::fread(chunk, 1, sizeof chunk, pipe)) > 0;) out.append(chunk, n);
    ::pclose(pipe);
  }
  return out;
}

// The numbers following `key` on each line of `text` that has it.
std::vector<double> numbers_after(const std::string& text, const std::string& key) {
  std::vector<double> out;
  for (std::size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
    out.push_back(std::strtod(text.c_str() + at + key.size(), nullptr));
  }
  return out;
}

// Cyclone DDS's own ddsperf on the same loopback configuration, for the same payload sizes:
// best-effort samples of `batch_bytes` published as fast as possible (kS/s received by a
// subscriber process, the median second after the first), and ping-pong round trips of
// `snapshot_bytes` (the median of the per-second medians). Null when ddsperf is not installed.
nlohmann::json ddsperf_figures(std::size_t batch_bytes, std::size_t snapshot_bytes, int seconds) {
  if (output_of("command -v ddsperf").empty()) return nullptr;
  const std::string d = std::to_string(seconds), dd = std::to_string(seconds + 2);
  const std::string sub = output_of("(ddsperf -D " + dd + " -u sub & sleep 0.5; ddsperf -D " + d + " -u pub size " +
                                    std::to_string(batch_bytes) + " >/dev/null; wait) 2>&1");
  std::vector<double> rates = numbers_after(sub, " rate ");  // kS/s
  if (rates.size() > 2) rates.erase(rates.begin());           // the first second ramps up
  const std::string ping = output_of("(ddsperf -D " + dd + " pong & sleep 0.5; ddsperf -D " + d + " ping size " +
                                     std::to_string(snapshot_bytes) + "; wait) 2>&1");
  const std::vector<double> round_trip_us = numbers_after(ping, " 50% ");
  return {{"batch_bytes", batch_bytes},
          {"samples_per_second", rates.empty() ? 0.0 : 1000.0 * median(rates)},
          {"snapshot_bytes", snapshot_bytes},
          {"round_trip_p50_us", round_trip_us.empty() ? 0.0 : median(round_trip_us)}};
}

}  // namespace

// UDP beside Cyclone DDS (PROTOCOL.md §9) in one invocation: experience ingest
// (keyed, in memory) and snapshot propagation over each, alternating, and
// ddsperf for the same payload sizes.
nlohmann::json carrier_figures(const TransportBenchOptions& o) {
  std::vector<double> udp_rate, dds_rate;
  nlohmann::json runs = nlohmann::json::array();
  for (int r = 0; r < o.runs; ++r) {
    const nlohmann::json u = ingest(o.ingest_rate, o.ingest_seconds, false, Carrier::udp);
    const nlohmann::json d = ingest(o.ingest_rate, o.ingest_seconds, false, Carrier::dds);
    udp_rate.push_back(u["received_per_second"]);
    dds_rate.push_back(d["received_per_second"]);
    runs.push_back({{"udp", u}, {"dds", d}});
  }
  const nlohmann::json udp_propagation = propagation(o.propagation_samples, Carrier::udp);
  const nlohmann::json dds_propagation = propagation(o.propagation_samples, Carrier::dds);
  const std::size_t batch_bytes = ClientOptions{}.max_datagram;
  const std::size_t snapshot_bytes = udp_propagation.value("snapshot_bytes", std::size_t{0});
  const nlohmann::json perf = ddsperf_figures(batch_bytes, snapshot_bytes, 4);
  nlohmann::json out = {{"ingest", {{"udp_received_per_second_median", median(udp_rate)},
                                    {"dds_received_per_second_median", median(dds_rate)},
                                    {"dds_over_udp", median(dds_rate) / median(udp_rate)},
                                    {"runs", runs}}},
                        {"propagation", {{"udp", udp_propagation}, {"dds", dds_propagation}}},
                        {"ddsperf", perf}};
  if (!perf.is_null() && perf["samples_per_second"].get<double>() > 0) {
    // Experiences per datagram at the default datagram size: what ddsperf's samples would carry.
    const double per_datagram = static_cast<double>(
        (batch_bytes - proto::kOverhead - proto::kTagSize - proto::kBatchHeaderSize) /
        proto::experience_record_size(kState, kAction));
    out["ingest"]["dds_datagrams_over_ddsperf_samples"] =
        median(dds_rate) / per_datagram / perf["samples_per_second"].get<double>();
    out["propagation"]["dds_one_way_p50_over_ddsperf_half_round_trip"] =
        dds_propagation.value("p50_us", 0.0) / (0.5 * perf["round_trip_p50_us"].get<double>());
  }
  return out;
}

nlohmann::json transport_figures(const TransportBenchOptions& o) {
  nlohmann::json out;
  // In memory and with a data directory (durable acknowledgement), alternating, in one invocation.
  // Keyed (the default) and insecure alternate too (PROTOCOL.md §8).
  std::vector<nlohmann::json> ingests, durable_ingests, insecure_ingests, insecure_durable_ingests;
  for (int r = 0; r < o.runs; ++r) {
    g_keyed = true;
    ingests.push_back(ingest(o.ingest_rate, o.ingest_seconds, false));
    durable_ingests.push_back(ingest(o.ingest_rate, o.ingest_seconds, true));
    g_keyed = false;
    insecure_ingests.push_back(ingest(o.ingest_rate, o.ingest_seconds, false));
    insecure_durable_ingests.push_back(ingest(o.ingest_rate, o.ingest_seconds, true));
  }
  g_keyed = true;
  std::vector<double> received, durable_received, p50, p99, insecure_received, insecure_durable_received;
  for (const auto& i : ingests) received.push_back(i["received_per_second"]);
  for (const auto& i : insecure_ingests) insecure_received.push_back(i["received_per_second"]);
  for (const auto& i : insecure_durable_ingests) insecure_durable_received.push_back(i["received_per_second"]);
  for (const auto& i : durable_ingests) {
    durable_received.push_back(i["received_per_second"]);
    p50.push_back(i["durable"]["ack_delay_ms"]["p50"]);
    p99.push_back(i["durable"]["ack_delay_ms"]["p99"]);
  }
  out["ingest"] = {{"received_per_second_median", median(received)}, {"runs", ingests}};
  out["ingest_insecure"] = {{"received_per_second_median", median(insecure_received)}, {"runs", insecure_ingests}};
  out["ingest_durable_insecure"] = {{"received_per_second_median", median(insecure_durable_received)},
                                    {"runs", insecure_durable_ingests}};
  out["ingest_durable"] = {{"received_per_second_median", median(durable_received)},
                           {"ack_delay_ms_p50_median", median(p50)}, {"ack_delay_ms_p99_median", median(p99)},
                           {"runs", durable_ingests}};
  out["propagation"] = propagation(o.propagation_samples);
  out["act_with_snapshots"] = act_while_publishing(o.acts, 100.0);
  g_keyed = false;
  out["act_with_snapshots_insecure"] = act_while_publishing(o.acts, 100.0);
  g_keyed = true;
  if (o.loop_seconds > 0) {
    out["loop"] = loop(o.loop_seconds, 15.0, kState, kAction);
    out["loop_hydra4x4"] = loop(o.loop_seconds, 15.0, 16, 4);  // the 4-joint, 4-axis head (Fig 7.8b)
  }
  return out;
}

}  // namespace wirefit
