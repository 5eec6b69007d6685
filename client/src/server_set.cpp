#include "server_set.hpp"

#include <cmath>

namespace wirefit {

int ServerSet::find(const link::Address& from) const noexcept {
  int index = -1;
  for (std::size_t i = 0; i < servers_.size(); ++i) {
    if (servers_[i].address == from) index = static_cast<int>(i);
  }
  return index;
}

std::uint64_t ServerSet::count_alive(std::int64_t now) const noexcept {
  return static_cast<std::uint64_t>(
      std::count_if(servers_.begin(), servers_.end(), [&](const ServerEntry& s) { return alive(s, now); }));
}

int ServerSet::discovered(const link::Address& from, int followed, std::uint64_t oldest_held, std::int64_t now) {
  std::size_t slot = servers_.size();
  if (slot == kMaxServers) {
    for (std::size_t i = 0; i < servers_.size(); ++i) {
      if (static_cast<int>(i) != followed && !alive(servers_[i], now)) slot = i;
    }
    if (slot == kMaxServers) return -1;
    servers_[slot] = ServerEntry{};
  } else {
    servers_.emplace_back();
  }
  ServerEntry& server = servers_[slot];
  server.address = from;
  // It may have missed what was sent before it was found.
  server.cursor = oldest_held;
  server.progress_ns = now;
  return static_cast<int>(slot);
}

int ServerSet::fail_over(int followed, std::int64_t now) const noexcept {
  if (followed < 0 || alive(servers_[static_cast<std::size_t>(followed)], now)) return -1;
  for (std::size_t i = 0; i < servers_.size(); ++i) {
    if (static_cast<int>(i) != followed && servers_[i].compatible && alive(servers_[i], now)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

int ServerSet::best(int followed, std::int64_t now) const noexcept {
  int best = -1;
  for (std::size_t i = 0; i < servers_.size(); ++i) {
    const ServerEntry& s = servers_[i];
    if (!s.compatible || !alive(s, now) || !std::isfinite(s.quality)) continue;
    if (best < 0 || s.quality < servers_[static_cast<std::size_t>(best)].quality) best = static_cast<int>(i);
  }
  if (best < 0 || best == followed) return -1;
  const double current = followed >= 0 ? servers_[static_cast<std::size_t>(followed)].quality
                                       : std::numeric_limits<double>::quiet_NaN();
  if (std::isfinite(current) && servers_[static_cast<std::size_t>(best)].quality > 0.9 * current) return -1;
  return best;
}

}  // namespace wirefit
