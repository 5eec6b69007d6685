// The in-process link: peers of one named bus post copies of what they send
// onto each other's io_context. What a peer has not taken yet is bounded in
// bytes; beyond the bound a datagram is dropped and counted, as a socket's
// full receive buffer drops it.
#include <atomic>
#include <map>
#include <mutex>
#include <random>
#include <vector>
#include <boost/asio/post.hpp>

#include "wirefit/link/link.hpp"

namespace wirefit::link {
namespace {

namespace asio = boost::asio;

constexpr std::size_t kPendingBytes = std::size_t{16} << 20;

struct Peer {
  asio::io_context* io = nullptr;
  std::uint8_t index = 0;
  Link::Receive receive;
  Link::Joined joined;
  std::atomic<std::size_t> pending{0};
  std::atomic<std::uint64_t> dropped{0};
};

struct Bus {
  std::mutex mutex;
  std::map<std::uint32_t, std::shared_ptr<Peer>> peers;
};

std::mutex registry_mutex;
std::map<std::string, std::weak_ptr<Bus>>& registry() {
  static std::map<std::string, std::weak_ptr<Bus>> buses;
  return buses;
}

std::shared_ptr<Bus> bus_named(const std::string& name) {
  std::lock_guard lock(registry_mutex);
  std::weak_ptr<Bus>& slot = registry()[name];
  std::shared_ptr<Bus> bus = slot.lock();
  if (!bus) slot = bus = std::make_shared<Bus>();
  return bus;
}

void deliver(const std::shared_ptr<Peer>& to, std::uint32_t from, std::span<const std::uint8_t> bytes) {
  if (to->pending.fetch_add(bytes.size()) + bytes.size() > kPendingBytes) {
    to->pending.fetch_sub(bytes.size());
    to->dropped.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  asio::post(*to->io, [to, from, copy = std::vector<std::uint8_t>(bytes.begin(), bytes.end())] {
    to->pending.fetch_sub(copy.size());
    to->receive(copy, peer_address(from, to->index), false);
  });
}

class MemoryLink final : public Link {
 public:
  MemoryLink(asio::io_context& io, const std::string& name) : name_(name), bus_(bus_named(name)) {
    self_->io = &io;
  }
  ~MemoryLink() override { stop(); }

  void start(std::uint8_t index, Receive receive, Joined joined) override {
    self_->index = index;
    self_->receive = std::move(receive);
    self_->joined = std::move(joined);
    std::lock_guard lock(bus_->mutex);
    do id_ = random_peer_id();
    while (bus_->peers.count(id_) != 0);
    for (const auto& entry : bus_->peers) {
      std::shared_ptr<Peer> peer = entry.second;
      asio::post(*peer->io, [peer] { peer->joined(); });
    }
    if (!bus_->peers.empty()) asio::post(*self_->io, [self = self_] { self->joined(); });
    bus_->peers.emplace(id_, self_);
  }

  void stop() override {
    std::lock_guard lock(bus_->mutex);
    bus_->peers.erase(id_);
  }

  bool send(std::span<const std::uint8_t> bytes, const Address& to) override {
    std::lock_guard lock(bus_->mutex);
    if (to.bytes == broadcast().bytes) {
      for (const auto& [id, peer] : bus_->peers) {
        if (id != id_) deliver(peer, id_, bytes);
      }
      return true;
    }
    const auto it = bus_->peers.find(peer_id(to));
    if (it == bus_->peers.end()) return true;  // gone: as a datagram to a closed port, lost
    deliver(it->second, id_, bytes);
    return true;
  }

  bool discovers() const noexcept override { return true; }
  std::string describe(const Address& peer) const override {
    char text[16];
    std::snprintf(text, sizeof text, "%08x", peer_id(peer));
    return "mem " + std::string(text);
  }
  std::string name() const override { return "mem://" + name_; }
  std::uint64_t dropped() const noexcept override { return self_->dropped.load(std::memory_order_relaxed); }

 private:
  std::string name_;
  std::shared_ptr<Bus> bus_;
  std::shared_ptr<Peer> self_ = std::make_shared<Peer>();
  std::uint32_t id_ = 0;
};

}  // namespace

std::uint32_t random_peer_id() {
  static std::mutex mutex;
  static std::mt19937 draw{std::random_device{}()};
  std::lock_guard lock(mutex);
  std::uint32_t id = 0;
  while (id == 0) id = static_cast<std::uint32_t>(draw());
  return id;
}

std::unique_ptr<Link> make_memory_link(asio::io_context& io, const std::string& bus) {
  if (bus.empty()) throw std::invalid_argument("mem:// needs a bus name");
  return std::make_unique<MemoryLink>(io, bus);
}

}  // namespace wirefit::link
