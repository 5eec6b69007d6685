#pragma once
// The think server's store: the data directory's session directories (the
// HELLO, the experience log, the snapshot files), restoring them at start,
// group commit of the logs and the snapshot files (PROTOCOL.md §6-7). With
// no data directory it keeps nothing and calls what is received durable.

#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include "wirefit/common/workers.hpp"

#include "wirefit/proto/datagram.hpp"
#include "wirefit/server/options.hpp"

#include "delivery.hpp"

namespace wirefit::server {

struct Session;
class SessionRegistry;

class Store {
 public:
  explicit Store(const ServerOptions& options);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  bool keeps() const noexcept { return !options_.data_dir.empty(); }
  /// Every session directory, made into a session of `registry` (before
  /// start). Throws std::runtime_error when the data directory cannot take a
  /// file, its fsync and a rename now.
  void restore_all(SessionRegistry& registry);
  /// Give a session being made of `hello` its directory: the HELLO written
  /// (a new session), its log opened and replayed into its replay buffer, the
  /// newest snapshot that decodes restored. Throws when the files cannot be used.
  void open(Session& s, const proto::Hello& hello, bool from_disk) const;

  /// Start the commit thread and, keeping, the snapshot thread, over the
  /// sessions of `registry`; `delivery` (Delivery::durable_soon) outlives them.
  void start(const SessionRegistry& registry, Delivery& delivery);
  /// Stop them, then commit every log and write every snapshot. Idempotent.
  void stop();

  /// Group commit: close the group of records logged so far, write and
  /// fsync it, and only then call their clients' experiences durable.
  bool commit(Session& s);
  /// Write the snapshot file (the previous one kept as snapshot.bin.1).
  void persist(Session& s);
  /// Whether every session of `registry` can persist now; otherwise why not.
  bool healthy(const SessionRegistry& registry, std::string& why) const;

 private:
  std::string session_dir(std::uint32_t id) const;

  const ServerOptions& options_;
  const SessionRegistry* registry_ = nullptr;
  Delivery* delivery_ = nullptr;
  std::mutex mutex_;  // the two threads' wait
  std::condition_variable wake_;
  Workers workers_;  // the committer (0) and the persister (1)
};

}  // namespace wirefit::server
