#include "client_table.hpp"

#include <algorithm>

#include "prometheus.hpp"

namespace wirefit::server {

namespace {

// The transport's counters of a session, in /metrics and in the session's /status object alike
// (the core's are its metrics table's).
struct SessionRow {
  const char* key;
  const char* metric;
  const char* type;
  const char* help;
  std::atomic<std::uint64_t> SessionLink::*field;
};
constexpr SessionRow kSessionRows[] = {
    {"clients", "wirefit_session_clients", "gauge", "clients known", &SessionLink::client_count},
    {"datagrams", "wirefit_session_datagrams_total", "counter", "experience datagrams accepted",
     &SessionLink::datagrams},
    {"datagrams_lost", "wirefit_session_datagrams_lost_total", "counter",
     "datagrams missing from the clients' sequences", &SessionLink::lost},
    {"datagrams_reordered", "wirefit_session_datagrams_reordered_total", "counter",
     "datagrams that arrived after a later one of the same client", &SessionLink::reordered},
};

}  // namespace

SessionLink& ClientTable::link_of(std::uint32_t session) {
  std::lock_guard lock(mutex_);
  auto& link = links_[session];
  if (!link) link = std::make_unique<SessionLink>();
  return *link;
}

SessionLink* ClientTable::find_link(std::uint32_t session) {
  std::lock_guard lock(mutex_);
  const auto it = links_.find(session);
  return it == links_.end() ? nullptr : it->second.get();
}

ClientEntry* ClientTable::find(SessionLink& link, std::uint32_t sender, const link::Address& from) {
  for (ClientEntry& c : link.clients) {
    if (c.sender == sender && c.endpoint == from) return &c;
  }
  return nullptr;
}

ClientTable::Admitted ClientTable::admitted(std::uint32_t session, std::uint32_t sender, const link::Address& from) {
  SessionLink* link = find_link(session);
  ClientEntry* client = link == nullptr ? nullptr : find(*link, sender, from);
  return client == nullptr ? Admitted{} : Admitted{link, client};
}

ClientEntry* ClientTable::admit(SessionLink& link, std::uint32_t sender, const link::Address& from) {
  if (ClientEntry* c = find(link, sender, from)) return c;
  if (link.clients.size() >= max_clients_) {
    // Replace the client heard from least recently if it has gone quiet.
    auto oldest = std::min_element(link.clients.begin(), link.clients.end(),
                                   [](const auto& a, const auto& b) { return a.heard_ns < b.heard_ns; });
    if (steady_ns() - oldest->heard_ns < timeout_ns_) return nullptr;
    *oldest = ClientEntry{};
    oldest->endpoint = from;
    oldest->sender = sender;
    return &*oldest;
  }
  ClientEntry& added = link.clients.emplace_back();
  added.endpoint = from;
  added.sender = sender;
  link.client_count.store(link.clients.size());
  return &link.clients.back();
}

bool ClientTable::taken_elsewhere(const SessionLink& link, std::uint32_t sender, const link::Address& from) const {
  const std::int64_t now = steady_ns();
  return std::any_of(link.clients.begin(), link.clients.end(), [&](const ClientEntry& c) {
    return c.sender == sender && !(c.endpoint == from) && live(c, now);
  });
}

void ClientTable::heard(SessionLink& link, ClientEntry& c, std::uint64_t sequence) {
  c.heard_ns = steady_ns();
  if (c.datagrams > 0 && sequence > c.next_sequence) {
    link.lost.fetch_add(sequence - c.next_sequence, std::memory_order_relaxed);
  } else if (c.datagrams > 0 && sequence < c.next_sequence) {
    link.reordered.fetch_add(1, std::memory_order_relaxed);
  }
  c.next_sequence = std::max(c.next_sequence, sequence + 1);
  ++c.datagrams;
}

void ClientTable::write_metrics(std::ostream& m) const {
  std::lock_guard lock(mutex_);
  std::vector<std::pair<std::uint32_t, const SessionLink*>> links;
  for (const auto& [id, link] : links_) links.emplace_back(id, link.get());
  const auto id = [&](std::size_t i) { return links[i].first; };
  for (const SessionRow& r : kSessionRows) {
    prometheus::per_session(m, r.metric, r.type, r.help, links.size(), id,
                            [&](std::size_t i) { return ((*links[i].second).*r.field).load(); });
  }
}

void ClientTable::decorate(nlohmann::json& sessions) const {
  std::lock_guard lock(mutex_);
  for (auto& s : sessions) {
    const auto it = links_.find(s["session"].get<std::uint32_t>());
    const bool known = it != links_.end();
    for (const SessionRow& r : kSessionRows) s[r.key] = known ? ((*it->second).*r.field).load() : 0;
    // The clients heard within the client timeout, as of the last heartbeat round.
    nlohmann::json heard = nlohmann::json::array();
    if (known) {
      std::lock_guard heard_lock(it->second->heard_mutex);
      for (const HeardClient& c : it->second->heard) {
        heard.push_back({{"sender", c.sender}, {"via", c.via}, {"heard_seconds_ago", c.seconds_ago}});
      }
    }
    s["clients_heard"] = std::move(heard);
  }
}

}  // namespace wirefit::server
