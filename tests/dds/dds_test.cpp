// The DDS types, QoS and addresses (PROTOCOL.md §9) against Cyclone DDS on
// loopback (deploy/cyclonedds-loopback.xml, set by ctest as CYCLONEDDS_URI).
// Every wait is bounded; every test uses a partition of its own (its process
// id), so tests running at once do not hear each other.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <string>
#include <vector>

#include "wirefit.h"
#include "wirefit/dds/qos.hpp"

namespace wirefit::dds {
namespace {

constexpr dds_duration_t kWait = DDS_SECS(30);  // an upper bound, not a timing expectation

std::string own_partition(const char* test) { return std::string(test) + "-" + std::to_string(::getpid()); }

// A participant with one publisher and one subscriber in a partition.
struct Node {
  explicit Node(const std::string& partition, std::uint32_t domain = 0) {
    participant = dds_create_participant(domain, nullptr, nullptr);
    EXPECT_GT(participant, 0) << dds_strretcode(participant);
    const Qos p = partition_qos(partition);
    publisher = dds_create_publisher(participant, p.get(), nullptr);
    subscriber = dds_create_subscriber(participant, p.get(), nullptr);
  }
  ~Node() { dds_delete(participant); }
  dds_entity_t topic(const dds_topic_descriptor_t* type, const char* name, const Qos& qos) const {
    return dds_create_topic(participant, type, name, qos.get(), nullptr);
  }
  dds_entity_t participant = 0, publisher = 0, subscriber = 0;
};

// Wait until `reader` has data (or the bound passes); true when it has.
bool wait_for_data(dds_entity_t participant, dds_entity_t reader) {
  const dds_entity_t ws = dds_create_waitset(participant);
  const dds_entity_t rc = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(ws, rc, 0);
  const dds_return_t n = dds_waitset_wait(ws, nullptr, 0, kWait);
  dds_delete(rc);
  dds_delete(ws);
  return n > 0;
}

// Wait until `writer` is matched by `count` readers.
bool wait_for_readers(dds_entity_t participant, dds_entity_t writer, std::uint32_t count) {
  dds_set_status_mask(writer, DDS_PUBLICATION_MATCHED_STATUS);
  const dds_entity_t ws = dds_create_waitset(participant);
  dds_waitset_attach(ws, writer, 0);
  const dds_time_t until = dds_time() + kWait;
  bool matched = false;
  while (!matched && dds_time() < until) {
    dds_publication_matched_status_t st{};
    dds_get_publication_matched_status(writer, &st);
    matched = st.current_count >= count;
    if (!matched) dds_waitset_wait_until(ws, nullptr, 0, until);
  }
  dds_delete(ws);
  return matched;
}

void fill(dds_sequence_octet& seq, const std::vector<std::uint8_t>& bytes) {
  seq._buffer = const_cast<std::uint8_t*>(bytes.data());
  seq._length = seq._maximum = static_cast<std::uint32_t>(bytes.size());
  seq._release = false;
}

std::vector<std::uint8_t> bytes_of(const dds_sequence_octet& seq) {
  return {seq._buffer, seq._buffer + seq._length};
}

wirefit_dds_Snapshot snapshot_sample(std::uint64_t id, const std::vector<std::uint8_t>& bytes) {
  wirefit_dds_Snapshot s{};
  s.session = 7;
  s.server = 42;
  s.serial = id;
  s.snapshot_id = id;
  fill(s.payload, bytes);
  return s;
}

TEST(DdsAddress, DomainAndPartitionAreParsedAndTheRestRefused) {
  Address a;
  EXPECT_EQ(parse_address("dds://0/lab", a), "");
  EXPECT_EQ(a, (Address{0, "lab"}));
  EXPECT_EQ(parse_address("dds://232/robots.floor-2_a", a), "");
  EXPECT_EQ(a, (Address{232, "robots.floor-2_a"}));
  const Address before = a;
  for (const char* bad : {"udp://0/lab", "dds://0", "dds://0/", "dds:///lab", "dds://233/lab", "dds://x/lab",
                          "dds://-1/lab", "dds://0/a*b", "dds://0/a/b"}) {
    EXPECT_NE(parse_address(bad, a), "") << bad;
    EXPECT_EQ(a, before) << bad << " changed the address";
  }
  EXPECT_NE(parse_address("dds://0/" + std::string(65, 'p'), a), "");
  EXPECT_EQ(parse_address("dds://0/" + std::string(64, 'p'), a), "");
}

// A snapshot writer or reader of `node`, with §9's snapshot QoS.
dds_entity_t snapshot_writer(const Node& node) {
  const dds_entity_t topic = node.topic(&wirefit_dds_Snapshot_desc, kSnapshotTopic, snapshot_qos());
  return topic > 0 ? dds_create_writer(node.publisher, topic, snapshot_qos().get(), nullptr) : topic;
}
dds_entity_t snapshot_reader(const Node& node) {
  const dds_entity_t topic = node.topic(&wirefit_dds_Snapshot_desc, kSnapshotTopic, snapshot_qos());
  return topic > 0 ? dds_create_reader(node.subscriber, topic, snapshot_qos().get(), nullptr) : topic;
}

// Write two snapshots of session 7 from server 42, ids `id` and `id` + 1.
bool write_two(dds_entity_t writer, std::uint64_t id, const std::vector<std::uint8_t>& older,
               const std::vector<std::uint8_t>& newer) {
  wirefit_dds_Snapshot a = snapshot_sample(id, older), b = snapshot_sample(id + 1, newer);
  return writer > 0 && dds_write(writer, &a) == DDS_RETCODE_OK && dds_write(writer, &b) == DDS_RETCODE_OK;
}

struct Received {
  std::uint32_t session, server;
  std::uint64_t snapshot_id;
  std::vector<std::uint8_t> payload;
  bool operator==(const Received&) const = default;
};

// Wait for the reader's data, then take everything it holds (up to 4).
std::vector<Received> take_snapshots(const Node& node, dds_entity_t reader) {
  std::vector<Received> out;
  if (!wait_for_data(node.participant, reader)) return out;
  void* samples[4] = {};
  dds_sample_info_t infos[4];
  const dds_return_t n = dds_take(reader, samples, infos, 4, 4);
  for (dds_return_t i = 0; i < n; ++i) {
    if (!infos[i].valid_data) continue;
    const auto* got = static_cast<const wirefit_dds_Snapshot*>(samples[i]);
    out.push_back({got->session, got->server, got->snapshot_id, bytes_of(got->payload)});
  }
  if (n > 0) dds_return_loan(reader, samples, n);
  return out;
}

// §9's snapshot QoS: a reader that joins after two snapshots were written
// gets the newest one, and only it, from the writer's history.
TEST(DdsQos, ALateJoiningReaderGetsTheNewestSnapshotOnly) {
  const std::string partition = own_partition("late");
  Node server(partition);
  const std::vector<std::uint8_t> first(300, 1), second(5000, 2);
  ASSERT_TRUE(write_two(snapshot_writer(server), 1, first, second));
  Node client(partition);
  const dds_entity_t reader = snapshot_reader(client);
  ASSERT_GT(reader, 0);
  EXPECT_EQ(take_snapshots(client, reader), (std::vector<Received>{{7, 42, 2, second}}));
}

// The same across processes, through the loopback configuration's
// discovery: a server process writes, a client process started after it
// reads the newest snapshot. (ctest runs each test in a process of its own,
// so this one forks before its process has touched DDS.)
TEST(DdsQos, AnotherProcessJoiningLateGetsTheNewestSnapshot) {
  const std::string partition = own_partition("process");
  const std::vector<std::uint8_t> old_one(100, 3), new_one(20000, 4);
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  const pid_t child = ::fork();  // before this process touches DDS
  ASSERT_GE(child, 0);
  if (child == 0) {
    char status = 1;
    {
      Node server(partition);
      status = write_two(snapshot_writer(server), 10, old_one, new_one) ? 0 : 1;
      (void)!::write(ready[1], &status, 1);
      char d = 0;
      (void)!::read(done[0], &d, 1);  // keep the writer (and its history) until the reader has read
    }
    ::_exit(status);
  }
  char c = 1;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ASSERT_EQ(c, 0) << "the server process could not write";
  {
    Node client(partition);
    const dds_entity_t reader = snapshot_reader(client);
    EXPECT_GT(reader, 0);
    EXPECT_EQ(take_snapshots(client, reader), (std::vector<Received>{{7, 42, 11, new_one}}));
  }
  (void)!::write(done[1], "x", 1);
  int status = -1;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
}

// The loopback configuration allows the participants a multi-process test
// needs: 16 processes hold one each at once (Cyclone DDS's default of
// automatic participant indices allows about 10 on loopback: the same file
// without MaxAutoParticipantIndex lets 9 of the 16 have one).
TEST(DdsConfiguration, SixteenProcessesHoldAParticipantEachAtOnce) {
  constexpr int kProcesses = 16;
  int ready[2], done[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(done), 0);
  std::vector<pid_t> children;
  for (int i = 0; i < kProcesses; ++i) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      const dds_entity_t participant = dds_create_participant(0, nullptr, nullptr);
      const char c = participant > 0 ? 0 : 1;
      (void)!::write(ready[1], &c, 1);
      char d = 0;
      (void)!::read(done[0], &d, 1);  // hold it until every process has one
      if (participant > 0) dds_delete(participant);
      ::_exit(c);
    }
    children.push_back(child);
  }
  int created = 0;
  for (int i = 0; i < kProcesses; ++i) {
    char c = 1;
    ASSERT_EQ(::read(ready[0], &c, 1), 1);
    created += c == 0 ? 1 : 0;
  }
  for (int i = 0; i < kProcesses; ++i) (void)!::write(done[1], "x", 1);
  for (const pid_t child : children) {
    int status = -1;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
  }
  EXPECT_EQ(created, kProcesses);
}

// Experiences: best-effort and volatile, so a reader gets what is written
// after it matched, in order, and nothing from before it existed.
TEST(DdsQos, ExperienceBatchesArriveInOrderAndOnlyAfterTheReaderExists) {
  const std::string partition = own_partition("batches");
  Node client(partition), server(partition);
  const dds_entity_t topic = client.topic(&wirefit_dds_ExperienceBatch_desc, kExperienceTopic, experience_qos(64));
  const dds_entity_t writer = dds_create_writer(client.publisher, topic, experience_qos(64).get(), nullptr);
  ASSERT_GT(writer, 0);
  std::vector<std::uint8_t> early(10, 9);
  wirefit_dds_ExperienceBatch b{};
  b.session = 3;
  b.client = 5;
  b.serial = 0;
  fill(b.payload, early);
  ASSERT_EQ(dds_write(writer, &b), DDS_RETCODE_OK);  // before any reader: not kept (volatile)

  const dds_entity_t stopic = server.topic(&wirefit_dds_ExperienceBatch_desc, kExperienceTopic, experience_qos(64));
  const dds_entity_t reader = dds_create_reader(server.subscriber, stopic, experience_qos(64).get(), nullptr);
  ASSERT_GT(reader, 0);
  ASSERT_TRUE(wait_for_readers(client.participant, writer, 1));
  std::vector<std::vector<std::uint8_t>> sent;
  for (std::uint64_t i = 1; i <= 5; ++i) {
    sent.emplace_back(100 * i, static_cast<std::uint8_t>(i));
    b.serial = i;
    fill(b.payload, sent.back());
    ASSERT_EQ(dds_write(writer, &b), DDS_RETCODE_OK);
  }
  std::vector<std::uint64_t> serials;
  while (serials.size() < 5 && wait_for_data(server.participant, reader)) {
    void* samples[8] = {};
    dds_sample_info_t infos[8];
    const dds_return_t n = dds_take(reader, samples, infos, 8, 8);
    for (dds_return_t i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* got = static_cast<const wirefit_dds_ExperienceBatch*>(samples[i]);
      serials.push_back(got->serial);
      EXPECT_EQ(bytes_of(got->payload), sent.at(got->serial - 1));
    }
    if (n > 0) dds_return_loan(reader, samples, n);
  }
  EXPECT_EQ(serials, (std::vector<std::uint64_t>{1, 2, 3, 4, 5}));
}

// Every sequence is bounded (the IDL): a writer refuses a batch beyond one
// datagram's payload, and a HELLO beyond its bound, and sends nothing.
TEST(DdsTypes, ASampleBeyondItsBoundIsRefused) {
  Node node(own_partition("bounds"));
  const dds_entity_t topic = node.topic(&wirefit_dds_ExperienceBatch_desc, kExperienceTopic, experience_qos(4));
  const dds_entity_t writer = dds_create_writer(node.publisher, topic, experience_qos(4).get(), nullptr);
  ASSERT_GT(writer, 0);
  std::vector<std::uint8_t> too_long(wirefit_dds_kMaxBatchBytes + 1, 0), longest(wirefit_dds_kMaxBatchBytes, 0);
  wirefit_dds_ExperienceBatch b{};
  fill(b.payload, too_long);
  EXPECT_LT(dds_write(writer, &b), 0);
  fill(b.payload, longest);
  EXPECT_EQ(dds_write(writer, &b), DDS_RETCODE_OK);
  const dds_entity_t htopic = node.topic(&wirefit_dds_Hello_desc, kHelloTopic, latest_qos());
  const dds_entity_t hwriter = dds_create_writer(node.publisher, htopic, latest_qos().get(), nullptr);
  std::vector<std::uint8_t> hello(wirefit_dds_kMaxHelloBytes + 1, 0);
  wirefit_dds_Hello h{};
  fill(h.payload, hello);
  EXPECT_LT(dds_write(hwriter, &h), 0);
}

}  // namespace
}  // namespace wirefit::dds
