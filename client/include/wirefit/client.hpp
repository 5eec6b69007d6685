#pragma once
/// @file
/// The act client: what a robot embeds in its control loop (act-learn-think,
/// §5.3, Fig 5.6; the datagrams are proto/PROTOCOL.md).
///
///     wirefit::ClientOptions options;
///     options.state_size = 6;
///     options.action_size = 2;
///     options.servers = {"udp://127.0.0.1:7700"};   // empty: learn in-process
///     options.session = 3;
///     proto::read_key_file("robot-3.key", options.key.emplace());  // its own key, PROTOCOL.md §8
///     wirefit::Client client(options);
///     ...
///     client.act(state, action);                    // real-time safe
///     client.learn({prev_state, action, state, reward});  // never blocks
///
/// With no server the same Client runs the act-learn-think-MT learner in
/// process (the embedded default); with servers it streams CRC-checked
/// experiences to every one of them over UDP and applies the weight
/// snapshots that the server it follows pushes back. Either way `act` keeps
/// working on the last good weights whatever the network does.
///
/// Threads: `act`, `greedy`, `learn`, `learn_vetoed` and `reset_filter` belong to one
/// thread (the control loop); `stats`, `snapshot` and the `wait_for_*` calls
/// may be made from any thread.

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "wirefit/common/act_result.hpp"
#include "wirefit/common/experience.hpp"
#include "wirefit/common/parameters.hpp"
#include "wirefit/common/sanity.hpp"
#include "wirefit/common/snapshot.hpp"
#include "wirefit/common/status.hpp"
#include "wirefit/common/think_options.hpp"
#include "wirefit/proto/auth.hpp"
#include "wirefit/proto/decode_error.hpp"

namespace wirefit {

/// What a robot's code names is in `wirefit::`: the key type and the key
/// reader live with the protocol (wirefit/proto/auth.hpp) and are named here too.
using proto::Key;
using proto::read_key_file;
using proto::read_public_key_file;

class ReplayTransform;  // wirefit/common/replay_transform.hpp, for set_replay_transform

/// Robot-side safety filters applied to every action `act` returns (§5.4).
struct ActionFilter {
  /// Per-component limits inside [-1, 1]; empty means [-1, 1].
  std::vector<double> lower, upper;
  /// Largest change of any component from one act to the next (an
  /// acceleration limit when actions are velocities); 0 turns it off.
  double max_change = 0.0;
  /// Empty when usable for `action_size` components.
  std::string validate(int action_size) const;
};

/// The learner parameters a client starts from, for a plant the project has
/// never seen, sampled at 10-50 Hz in its own units (docs/EMBEDDING.md, "The client's
/// defaults"; docs/RESULTS.md measures them): the modern learner's defaults
/// (modern_parameters(): wire fitting with TD3's target networks, clipped
/// double Q, target smoothing and minibatch Adam, Q3C's action-conditioned
/// values with wire ascent, an online signal scaling that keeps following
/// the plant's states and rewards, a divergence watch in the learner's
/// units, temporally correlated exploration, gamma 0.99). On held-out
/// seeds of Gymnasium's Pendulum-v1 it reaches a median greedy return of
/// -155 in 20,000 steps, where the thesis's learner with the earlier client
/// defaults reaches -243; a cart-pole swing-up 95% of the way from random
/// to a hand-coded controller, a mountain car's flag on every seed.
/// LearnerParameters{} stays the thesis's, for its tasks.
inline LearnerParameters client_parameters() { return modern_parameters(); }

/// The thesis's learner as a client started it before the modern learner:
/// online scaling, gamma 0.9, k 0.3, 20 hidden units and a wire bound of
/// 0.95 (gamma 0.8 looks about 5 steps ahead, too short for a plant to see
/// the return of an effort; the thesis chose 0.8 on the boat and calls it
/// too low for pure delayed reward, §4.4.1). Kept for comparison
/// (`wirefit-sim --defaults client-thesis`, docs/RESULTS.md).
inline LearnerParameters thesis_client_parameters() {
  LearnerParameters p;
  p.scaling.mode = ScalingMode::online;
  p.gamma = 0.9;
  p.advantage_k = 0.3;
  p.hidden = 20;
  p.wire_bound = 0.95;
  return p;
}

struct ClientOptions {
  int state_size = 0;
  int action_size = 0;
  /// The learner's parameters. With servers they travel in HELLO and the
  /// session's server trains with them; exploration stays on the client.
  LearnerParameters parameters = client_parameters();
  /// `udp://HOST:PORT` of each think server; experiences go to all of them
  /// and weights come from the one followed. Empty: think in process.
  std::vector<std::string> servers;
  std::uint32_t session = 1;     ///< the learning session this robot feeds
  std::uint32_t client_id = 0;   ///< sender id on the wire; 0 picks a random one
  /// With servers: the session's key (PROTOCOL.md §8; proto::read_key_file): this robot's own,
  /// derived from the server's master key for `session` (wirefit-keygen --robot), unless the
  /// server runs --shared-key. Every datagram is sealed with it, and only datagrams sealed with
  /// it are taken.
  std::optional<proto::Key> key;
  /// With servers: the public key of the server's signing key (wirefit-keygen --signing; FILE.pub,
  /// proto::read_public_key_file). With it only snapshots that server signed are applied, and
  /// only an instance that proved itself is followed (PROTOCOL.md §8). A keyed remote client
  /// needs it, or `unpinned`.
  std::optional<proto::Key> server_public_key;
  /// With servers and a key, no `server_public_key`: take weights from any holder of the session
  /// key, which every robot of the session is. Off by default: a robot must not be drivable by
  /// another robot's key; set it only where every key holder is trusted (a lab, a test).
  bool unpinned = false;
  /// With servers and no key: send and take untagged datagrams (a trusted
  /// lab network only). A remote client needs one of `key` and `insecure`.
  bool insecure = false;
  /// Start from this snapshot file (same shape); empty starts from random weights.
  std::string initial_snapshot;
  SanityLimits state_limits;     ///< §6.7.1: states outside are refused with out_of_limits
  ActionFilter filter;

  // Transport tuning (remote only).
  std::size_t queue_capacity = 4096;  ///< experiences waiting for the I/O thread (drop-oldest)
  /// Experiences kept after sending until every server says they are durable (PROTOCOL.md §6), and
  /// resent to a server that restarted; bytes: this times the record size (1 + 8 + 8(2S + A)). At
  /// least one datagram's worth is kept.
  std::size_t resend_capacity = 16384;
  std::size_t max_datagram = 1472;    ///< bytes per datagram (fits a 1500-byte MTU)
  std::chrono::microseconds flush_interval{1000};  ///< how often queued experiences are sent
  std::chrono::milliseconds hello_interval{250};   ///< HELLO and HEARTBEAT to every server
  /// Silence after which a server counts as gone and the client follows another (checked every
  /// flush): a server that serves speaks at least every heartbeat (250 ms), so failover takes
  /// under a second.
  std::chrono::milliseconds server_timeout{800};
  /// With several servers: follow the one whose quality figure (PROTOCOL.md §4 HEARTBEAT: the RMS
  /// advantage-learning error of its weights over the session's newest experiences) is lowest,
  /// re-chosen every hello_interval, moving only for one at least 10% lower. Off: follow the first
  /// server that answers until it goes silent.
  bool follow_best = false;

  ThreadedOptions local;  ///< the in-process think thread (no servers)
};

/// What a client has done; nothing it was given is lost without a count here.
struct ClientStats {
  bool remote = false;
  bool pinned = false;  ///< remote, and takes weights only from the server whose key it pins
  std::uint64_t acts = 0;
  std::uint64_t act_errors = 0;       ///< acts refused (bad state)
  std::uint64_t filtered = 0;         ///< acts changed by the safety filter
  std::uint64_t learned = 0;          ///< experiences accepted by learn
  std::array<std::uint64_t, status_count> rejected{};  ///< refused by learn, by Status
  std::uint64_t vetoes = 0;           ///< learn_vetoed calls that learned both experiences
  std::uint64_t queue_dropped = 0;    ///< oldest dropped because the queue was full
  // Remote only.
  std::uint64_t experiences_sent = 0; ///< experiences numbered and put in datagrams (to each server)
  std::uint64_t experiences_resent = 0;  ///< sent again to a server that restarted
  std::uint64_t durable_acknowledged = 0;  ///< every server says the experiences numbered below this are durable
  std::uint64_t unacknowledged = 0;       ///< sent, not yet durable at every server (in the resend buffer)
  /// Overwritten in the full resend buffer before every server said they were durable: a restart
  /// of such a server could lose them (counted, never silent).
  std::uint64_t unacknowledged_overwritten = 0;
  std::uint64_t resend_skipped = 0;       ///< gone from the resend buffer before a restarted server got them
  std::uint64_t resend_rewinds = 0;       ///< a live server's durable mark stalled: sent again from it (go-back-N)
  std::uint64_t datagrams_sent = 0;
  std::uint64_t send_errors = 0;      ///< datagrams the socket refused (counted, not retried)
  std::uint64_t datagrams_received = 0;
  std::array<std::uint64_t, proto::decode_error_count> received_rejected{};  ///< by DecodeError
  std::uint64_t chunks_received = 0;
  std::uint64_t snapshots_completed = 0;   ///< reassembled whole
  std::uint64_t snapshots_applied = 0;     ///< decoded, shape-checked and swapped in
  std::uint64_t snapshots_refused = 0;     ///< complete but corrupt or of the wrong shape
  std::uint64_t snapshots_abandoned = 0;   ///< partial snapshots overtaken by newer ones
  std::uint64_t cookies_received = 0;      ///< COOKIE answers to this client's HELLOs (PROTOCOL.md §8)
  std::uint64_t snapshots_bad_signature = 0;  ///< complete, but not signed by the pinned server key (never applied)
  std::uint64_t hellos_bad_signature = 0;     ///< server HELLOs not signed by the pinned key for this client's challenge (ignored; PROTOCOL.md §8)
  std::uint64_t chunks_wrong_size = 0;     ///< chunks of a snapshot not of the size this client's network gives (ignored)
  std::uint64_t server_switches = 0;       ///< failovers to another server
  std::uint64_t datagrams_ignored = 0;     ///< valid, but from no configured server, another session or a server not followed
  std::uint64_t server_restarts = 0;       ///< the followed server came back without its snapshots
  std::uint64_t weight_wait_timeouts = 0;  ///< wait_for_weights calls that timed out
  std::uint64_t snapshot_id = 0;           ///< id of the weights acted on (0: initial; in process: the count published)
  double weights_age_seconds = 0.0;        ///< since those weights were applied (in process: published), or the client started
  bool server_alive = false;               ///< the followed server spoke within server_timeout
  int followed_server = -1;                ///< index in ClientOptions::servers (over dds:// and mem://: in the order found) of the server followed (-1: none yet)
  std::uint32_t followed_server_id = 0;    ///< the followed server's sender id (its /status server_id; 0: none yet)
  double followed_quality = 0.0;           ///< the followed server's quality figure (lower is better; NaN: unknown)
  std::uint64_t best_switches = 0;         ///< follow_best: moves to a server with a better quality figure
  std::uint64_t servers_known = 0;         ///< servers named, or found on a dds:// or mem:// partition (at most 16 kept)
  std::uint64_t servers_heard = 0;         ///< of those, the ones that spoke within server_timeout
  // The learner's counts (remote: as of the applied snapshot).
  std::uint64_t stored = 0;             ///< experiences in the learner's replay history
  std::uint64_t replay_overwritten = 0; ///< local: stored experiences overwritten, oldest first, by a full replay buffer (a server reports its own)
  std::uint64_t replays = 0;
  std::uint64_t divergence_resets = 0;
  /// local: training rounds that left a weight non-finite and were undone
  /// (ThinkCounters::nonfinite_restores; a server reports its own)
  std::uint64_t nonfinite_restores = 0;
  /// local, Algorithm::modern: minibatch updates done, and those skipped
  /// because a gradient was not finite (ThinkCounters; a server reports its own)
  std::uint64_t updates = 0;
  std::uint64_t updates_skipped = 0;
  /// In process: stored experiences whose reward Eq 3.6 saturates (|r| > 2); when more than 10%
  /// of at least 1,000 are, the rewards want scaling down (rewards_mostly_saturated;
  /// docs/EMBEDDING.md, "Rewards and units"). A server reports its own per session.
  std::uint64_t rewards_saturated = 0;
  /// In process: stored experiences with a state component beyond +-2 under the scaling in use
  /// (the scaling misses states the plant reaches: use ScalingMode::following, the client's
  /// default, or a fixed scaling), and how often a following scaling widened. A server reports
  /// its own per session.
  std::uint64_t inputs_outside = 0;
  std::uint64_t scaling_widened = 0;
  /// In process: the last divergence reset's chosen-action value and the limit it was above
  /// (DivergenceParameters; NaN before any reset). A server reports its own per session.
  double divergence_value = std::numeric_limits<double>::quiet_NaN();
  double divergence_limit = std::numeric_limits<double>::quiet_NaN();
};

/// Extra outcome of `Client::act`.
struct ClientActResult : ActResult {
  bool filtered = false;  ///< the safety filter changed the learner's action
};

/// An action vetoed by the robot's safety system (§5.4): the learner
/// proposed one action, the robot executed another.
struct VetoedExperience {
  std::span<const double> state;         ///< x_t
  std::span<const double> proposed;      ///< u_t proposed by the learner
  std::span<const double> actual;        ///< u_t actually executed
  std::span<const double> next_state;    ///< x_{t+1}, measured after executing `actual`
  double reward_actual = 0.0;            ///< r(x_t, u_actual, x_{t+1})
  double reward_proposed = 0.0;          ///< r(x_t, u_proposed, x_{t+1}), Eq 5.4
  bool terminal = false;
};

class Client {
 public:
  /// Configuration happens here: throws std::invalid_argument naming a bad
  /// option, std::runtime_error when a snapshot or a server address cannot
  /// be used. Starts the think thread or the I/O thread.
  explicit Client(const ClientOptions& options);
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// Greedy action with exploration on the newest good weights, then the
  /// safety filter. Real-time safe: no allocation, no lock, no exception,
  /// bounded time. On an error status `action` is unchanged.
  Status act(std::span<const double> state, std::span<double> action,
             ClientActResult* result = nullptr) noexcept;

  /// The learned policy without exploration: the greedy action (§3.2) on
  /// the newest good weights, then the safety filter, as `act` does. For
  /// evaluating what has been learned, or for running it; real-time safe,
  /// and on an error status `action` is unchanged. Not counted as an act.
  Status greedy(std::span<const double> state, std::span<double> action,
                ClientActResult* result = nullptr) noexcept;

  /// Check an experience (§5.1, §6.7.1) and hand it to the learner. Never
  /// blocks; a full queue drops its oldest (counted). The action is the one
  /// actually executed.
  Status learn(const ExperienceView& experience) noexcept;

  /// Learn from a vetoed action twice (§5.4): Eq 5.1 (the actual action with
  /// its reward) and Eq 5.4 (the proposed action, the same next state and the
  /// reward the proposed action deserves). Both are checked before either is
  /// learned; returns the first refusal.
  Status learn_vetoed(const VetoedExperience& experience) noexcept;

  /// Forget the previous action of the acceleration filter (a new episode).
  void reset_filter() noexcept { have_previous_ = false; }

  /// For simulations that want the thesis's fixed thinks per action: block
  /// until the learner has thought about everything given so far and its
  /// weights are the ones `act` uses. Never call it in a real-time loop.
  /// Returns false on timeout (remote) or when the think thread is not running.
  /// Each call waits for everything learned up to it, up to its own
  /// `timeout`; a timeout is counted (`weight_wait_timeouts`) and does not
  /// change what a later call waits for.
  bool wait_for_weights(std::chrono::milliseconds timeout = std::chrono::seconds(2));
  /// Block until a compatible server has answered (true at once in process).
  /// For start-up checks; never call it in a real-time loop.
  bool wait_for_server(std::chrono::milliseconds timeout);

  /// The weights acted on (remote: the last applied snapshot; local: the learner's).
  Snapshot snapshot() const;
  /// Write snapshot() to `path` (proto/SNAPSHOT.md; atomically: a temporary
  /// file, fsync, rename), to start from later (ClientOptions::initial_snapshot)
  /// or to analyse (wirefit-inspect, the Python module). Not for the
  /// real-time loop: it allocates and writes a file.
  SnapshotError save_weights(const std::string& path) const;
  ClientStats stats() const noexcept;
  /// The learner's action before the safety filter, from the last successful act.
  std::span<const double> last_proposed() const noexcept { return proposed_; }
  bool remote() const noexcept;
  /// Rewrite replays (phantom targets, mirroring; §2.4.1). Only the
  /// in-process learner replays here; returns false for a remote client.
  bool set_replay_transform(const ReplayTransform* transform);
  int state_size() const noexcept { return state_size_; }
  int action_size() const noexcept { return action_size_; }

  class Backend;  ///< where acting and learning happen (in-process or a transport)

 private:
  bool apply_filter(std::span<double> action) noexcept;
  Status choose(std::span<const double> state, std::span<double> action, bool explore,
                ClientActResult* result) noexcept;

  int state_size_;
  int action_size_;
  ActionFilter filter_;
  std::vector<double> proposed_;   // act-thread-owned
  std::vector<double> previous_;   // act-thread-owned
  bool have_previous_ = false;
  std::atomic<std::uint64_t> filtered_{0};
  std::atomic<std::uint64_t> vetoes_{0};
  std::atomic<std::uint64_t> act_errors_{0};
  std::unique_ptr<Backend> backend_;
};

}  // namespace wirefit
