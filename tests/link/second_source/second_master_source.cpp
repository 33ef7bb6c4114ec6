// A second master-state source that knows OpenMaster only through msg/idl (compiled here by
// idlc) and the topic names of msg/README.md: no OpenMaster header or library. It stands for a
// bare DDS peer on the same domain — another console, a script, a misconfigured lab machine —
// writing valid master states on rt/<ns>/<side>/master_state. Used by the two-process tests of
// issue 18 item 6 (tests/apps/dds_second_source_test.cpp).
//
// Usage: second_master_source <domain> <namespace> <side right|left> <identity> <first_seq>
//                             <released_s> <engaged_s> [match_timeout_s]
// Waits (up to match_timeout_s, default 30) for a reader to match, then publishes at 200 Hz:
// released (clutch 0) for released_s, then engaged (clutch 1) for engaged_s; seq first_seq + k;
// every flag valid, version 1, a unit quaternion, a 1 cm sway of the tool point. Its writer
// announces "openmaster.console=<identity>;pid=<pid>;" in USER_DATA ("-": no USER_DATA).
// Confined to loopback by its own CycloneDDS configuration (interface lo, multicast off, peer
// localhost). Prints "second source: publishing" before the first sample and "second source:
// sent N" at the end; exit 0 when every write succeeded.

#include <dds/dds.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "openmaster_msgs/msg/MasterState.h"

namespace {

int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 8 && argc != 9) {
    std::fprintf(stderr,
                 "usage: %s <domain> <namespace> <right|left> <identity> <first_seq> "
                 "<released_s> <engaged_s> [match_timeout_s]\n",
                 argv[0]);
    return 2;
  }
  const auto domain = static_cast<dds_domainid_t>(std::atoi(argv[1]));
  const std::string ns = argv[2];
  const std::string side = argv[3];
  const std::string identity = argv[4];
  const auto first_seq = static_cast<uint32_t>(std::strtoul(argv[5], nullptr, 10));
  const double released_s = std::atof(argv[6]);
  const double engaged_s = std::atof(argv[7]);
  const double match_timeout_s = argc == 9 ? std::atof(argv[8]) : 30.0;
  if (side != "right" && side != "left") {
    std::fprintf(stderr, "side: right or left, got %s\n", side.c_str());
    return 2;
  }

  // Loopback only (interface lo, no multicast, unicast peer localhost), given to CycloneDDS the
  // way any bare DDS program would be configured: through CYCLONEDDS_URI.
  const std::string config = std::string("<General><Interfaces><NetworkInterface name=\"lo\"/>") +
                             "</Interfaces><AllowMulticast>false</AllowMulticast></General>" +
                             "<Discovery><ParticipantIndex>auto</ParticipantIndex>" +
                             "<MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>" +
                             "<Peers><Peer address=\"localhost\"/></Peers></Discovery>";
  setenv("CYCLONEDDS_URI", config.c_str(), 1);
  const dds_entity_t pp = dds_create_participant(domain, nullptr, nullptr);
  const std::string topic_name = "rt/" + ns + "/" + side + "/master_state";
  const dds_entity_t topic = dds_create_topic(pp, &openmaster_msgs_msg_dds__MasterState__desc,
                                              topic_name.c_str(), nullptr, nullptr);
  // The ROS 2 default profile, as any ROS 2 publisher would use it.
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  const std::string user_data =
      "openmaster.console=" + identity + ";pid=" + std::to_string(getpid()) + ";";
  if (identity != "-") dds_qset_userdata(qos, user_data.data(), user_data.size());
  const dds_entity_t writer = dds_create_writer(pp, topic, qos, nullptr);
  dds_delete_qos(qos);
  if (pp < 0 || topic < 0 || writer < 0) {
    std::fprintf(stderr, "entity creation failed: %s\n", dds_strretcode(pp < 0 ? pp : writer));
    return 1;
  }
  const dds_time_t match_deadline = dds_time() + static_cast<dds_time_t>(match_timeout_s * 1e9);
  dds_publication_matched_status_t st{};
  while ((dds_get_publication_matched_status(writer, &st) != 0 || st.current_count == 0) &&
         dds_time() < match_deadline) {
    dds_sleepfor(DDS_MSECS(5));
  }
  if (st.current_count == 0) {
    std::fprintf(stderr, "second source: no reader matched on %s\n", topic_name.c_str());
    dds_delete(pp);
    return 1;
  }
  dds_sleepfor(DDS_MSECS(300));  // let the reader's side of discovery settle too
  const int released = static_cast<int>(std::lround(released_s * 200.0));
  const int total = released + static_cast<int>(std::lround(engaged_s * 200.0));
  std::printf("second source: publishing %d samples on %s, seq %u.., identity '%s'\n", total,
              topic_name.c_str(), first_seq, identity.c_str());
  std::fflush(stdout);
  int failures = 0;
  const int64_t t0 = monotonic_ns();
  for (int k = 0; k < total; ++k) {
    const int64_t due = t0 + static_cast<int64_t>(k) * 5000000;
    for (int64_t now = monotonic_ns(); now < due; now = monotonic_ns()) {
      dds_sleepfor(due - now);
    }
    openmaster_msgs_msg_dds__MasterState_ m{};
    m.stamp_ns = monotonic_ns();
    m.seq = first_seq + static_cast<uint32_t>(k);
    m.side = side == "right" ? 0 : 1;
    m.clutch = k < released ? 0 : 1;
    m.flags = 15;
    m.version = 1;
    m.position[0] = 0.30 + 0.01 * std::sin(0.02 * k);
    m.position[1] = side == "right" ? -0.15 : 0.15;
    m.position[2] = 0.20;
    m.orientation[3] = 1.0;
    m.grasp = 0.2;
    if (dds_write(writer, &m) != DDS_RETCODE_OK) ++failures;
  }
  std::printf("second source: sent %d, %d write failures\n", total, failures);
  std::fflush(stdout);
  dds_delete(pp);
  return failures == 0 ? 0 : 1;
}
