// DDS Security on loopback with Debian's CycloneDDS plugins (DdsSecurityConfig): a test PKI made
// here with the openssl command (one CA for identities and permissions, a certificate per
// participant), a governance that refuses unauthenticated participants and encrypts discovery,
// liveliness and data, and permissions granting both identities every openmaster topic.
//   - two secured participants in two processes exchange MasterState;
//   - a participant without security sees no writer and no sample from a secured one;
//   - a secured participant whose identity the CA did not sign is not admitted;
//   - a missing security file is refused before anything is created, naming the key.
// Each test forks its peer before this process touches DDS (one test per process under ctest).

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "link/dds_transport.hpp"

namespace openmaster::link {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kSecond = 1'000'000'000;

bool sh(const std::string& cmd) { return std::system((cmd + " >/dev/null 2>&1").c_str()) == 0; }

// The test PKI and policy documents in `dir`.
struct Pki {
  fs::path dir;
  bool ok = false;

  explicit Pki(const fs::path& d) : dir(d) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const std::string D = "'" + dir.string() + "'";
    auto ec_key = [&](const std::string& name) {
      return sh("openssl ecparam -name prime256v1 -genkey -noout -out " + D + "/" + name + ".key");
    };
    ok = ec_key("ca") &&
         sh("openssl req -x509 -new -key " + D + "/ca.key -sha256 -days 3650 -subj " +
            "'/C=NL/O=OpenMaster Test/CN=OpenMaster Test CA' -out " + D + "/ca.pem");
    for (const char* who : {"console", "follower"}) {
      const std::string w = who;
      ok = ok && ec_key(w) &&
           sh("openssl req -new -key " + D + "/" + w +
              ".key -subj '/C=NL/O=OpenMaster Test/CN=" + w + "' -out " + D + "/" + w + ".csr") &&
           sh("openssl x509 -req -in " + D + "/" + w + ".csr -CA " + D + "/ca.pem -CAkey " + D +
              "/ca.key -CAcreateserial -days 3650 -sha256 -out " + D + "/" + w + ".pem");
    }
    // An identity from another CA.
    ok = ok && ec_key("rogue_ca") &&
         sh("openssl req -x509 -new -key " + D + "/rogue_ca.key -sha256 -days 3650 -subj " +
            "'/C=NL/O=Elsewhere/CN=Rogue CA' -out " + D + "/rogue_ca.pem") &&
         ec_key("rogue") &&
         sh("openssl req -new -key " + D +
            "/rogue.key -subj '/C=NL/O=OpenMaster Test/CN=console' -out " + D + "/rogue.csr") &&
         sh("openssl x509 -req -in " + D + "/rogue.csr -CA " + D + "/rogue_ca.pem -CAkey " + D +
            "/rogue_ca.key -CAcreateserial -days 3650 -sha256 -out " + D + "/rogue.pem");
    std::ofstream(dir / "governance.xml") << R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>230</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)";
    std::string grants;
    for (const char* who : {"console", "follower"}) {
      grants += std::string(R"(
    <grant name=")") +
                who + R"(">
      <subject_name>CN=)" +
                who + R"(,O=OpenMaster Test,C=NL</subject_name>
      <validity><not_before>2020-01-01T00:00:00</not_before><not_after>2040-01-01T00:00:00</not_after></validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>230</max></id_range></domains>
        <publish><topics><topic>rt/*</topic></topics></publish>
        <subscribe><topics><topic>rt/*</topic></topics></subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>)";
    }
    std::ofstream(dir / "permissions.xml") << R"(<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
  <permissions>)" << grants << R"(
  </permissions>
</dds>
)";
    for (const char* doc : {"governance", "permissions"}) {
      const std::string name = doc;
      ok = ok && sh("openssl smime -sign -in " + D + "/" + name + ".xml -text -out " + D + "/" +
                    name + ".p7s -signer " + D + "/ca.pem -inkey " + D + "/ca.key");
    }
  }

  [[nodiscard]] DdsSecurityConfig security(const std::string& who) const {
    DdsSecurityConfig s;
    s.enabled = true;
    s.identity_ca = (dir / "ca.pem").string();
    s.identity_certificate = (dir / (who + ".pem")).string();
    s.private_key = (dir / (who + ".key")).string();
    s.permissions_ca = (dir / "ca.pem").string();
    s.governance = (dir / "governance.p7s").string();
    s.permissions = (dir / "permissions.p7s").string();
    return s;
  }
};

class DdsSecurity : public ::testing::Test {
 protected:
  void SetUp() override {
    pki_ = std::make_unique<Pki>(fs::temp_directory_path() /
                                 ("openmaster_dds_security_" + std::to_string(getpid())));
    ASSERT_TRUE(pki_->ok) << "openssl could not build the test PKI in " << pki_->dir;
    config_.domain_id = 1 + static_cast<int>(getpid() % 200);
    config_.topic_namespace = "om_sec_" + std::to_string(getpid());
  }
  void TearDown() override {
    EXPECT_EQ(publisher_exit(), 0) << "the secured publisher did not run cleanly";
    fs::remove_all(pki_->dir);
  }
  // Exit status of the publisher child (waits for it; 0 when there is none).
  int publisher_exit() {
    if (child_ <= 0) return 0;
    int st = 0;
    waitpid(child_, &st, 0);
    child_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
  }
  // A publisher of MasterState (right hand, 200 Hz for `seconds`) in a child process. With
  // `match_timeout_s` > 0 it first waits that long for a matched reader (authentication and
  // discovery of two sanitized processes on a loaded machine take seconds) and fails (exit 4)
  // if none comes.
  void fork_publisher(const DdsConfig& cfg, double seconds, double match_timeout_s = 0.0) {
    child_ = fork();
    ASSERT_GE(child_, 0);
    if (child_ == 0) {
      int code = 0;
      try {
        DdsParticipant p(cfg);
        MasterStatePublisher pub(p, Side::kRight);
        if (match_timeout_s > 0.0 &&
            !pub.wait_for_subscribers(1, static_cast<int64_t>(match_timeout_s * 1e9))) {
          _exit(4);
        }
        const auto n = static_cast<uint32_t>(seconds * 200);
        for (uint32_t k = 0; k < n; ++k) {
          MasterState s;
          s.seq = k;
          s.stamp_ns = 1'000'000'000 + 5'000'000LL * k;
          s.flags = master_flags::kAll;
          s.position_W_m = {0.1, 0.2, 0.3 + 1e-4 * k};
          if (!pub.publish(s)) code = 3;
          std::this_thread::sleep_for(std::chrono::milliseconds(5));
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "publisher: %s\n", e.what());
        code = 2;
      }
      _exit(code);
    }
  }
  std::unique_ptr<Pki> pki_;
  DdsConfig config_;
  pid_t child_ = -1;
};

TEST_F(DdsSecurity, TwoSecuredProcessesExchangeMasterState) {
  DdsConfig pub_cfg = config_;
  pub_cfg.security = pki_->security("console");
  fork_publisher(pub_cfg, 6.0, 60.0);
  DdsConfig sub_cfg = config_;
  sub_cfg.security = pki_->security("follower");
  const std::string xml = dds_config_xml(sub_cfg);
  EXPECT_NE(xml.find("<Security><Authentication>"), std::string::npos) << xml;
  EXPECT_NE(xml.find("libdds_security_crypto.so"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<NetworkInterface name=\"lo\"/>"), std::string::npos) << xml;
  DdsParticipant p(sub_cfg);
  std::atomic<int> got{0};
  std::atomic<uint32_t> last_seq{0};
  MasterStateSubscriber sub(p, Side::kRight, [&](const MasterState& s, const ReceiveInfo&) {
    last_seq = s.seq;
    got.fetch_add(1);
  });
  // The publisher sends 6 s (1200 samples) once it has matched this reader.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (got.load() < 100 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_GE(got.load(), 100) << "the authenticated subscriber received too little";
  EXPECT_EQ(sub.stats().dropped, 0U);
  std::printf("secured: %d samples received (last seq %u)\n", got.load(), last_seq.load());
}

TEST_F(DdsSecurity, AnUnsecuredParticipantSeesNothingOfASecuredOne) {
  DdsConfig pub_cfg = config_;
  pub_cfg.security = pki_->security("console");
  fork_publisher(pub_cfg, 4.0);
  DdsParticipant p(config_);  // no security
  std::atomic<int> got{0};
  MasterStateSubscriber sub(p, Side::kRight,
                            [&](const MasterState&, const ReceiveInfo&) { got.fetch_add(1); });
  EXPECT_FALSE(sub.wait_for_publishers(1, 3 * kSecond));
  EXPECT_EQ(got.load(), 0);
  EXPECT_EQ(sub.stats().received, 0U);
}

TEST_F(DdsSecurity, AnIdentityFromAnotherCaIsNotAdmitted) {
  DdsConfig pub_cfg = config_;
  pub_cfg.security = pki_->security("console");
  fork_publisher(pub_cfg, 4.0);
  DdsConfig rogue = config_;
  rogue.security = pki_->security("console");
  rogue.security.identity_certificate = (pki_->dir / "rogue.pem").string();
  rogue.security.private_key = (pki_->dir / "rogue.key").string();
  rogue.security.identity_ca = (pki_->dir / "rogue_ca.pem").string();
  std::atomic<int> got{0};
  try {
    DdsParticipant p(rogue);
    MasterStateSubscriber sub(p, Side::kRight,
                              [&](const MasterState&, const ReceiveInfo&) { got.fetch_add(1); });
    EXPECT_FALSE(sub.wait_for_publishers(1, 3 * kSecond));
  } catch (const std::runtime_error&) {
    // Refused locally (permissions not signed by its CA): not admitted either.
  }
  EXPECT_EQ(got.load(), 0);
}

TEST_F(DdsSecurity, AMissingSecurityFileIsRefusedNamingIt) {
  DdsConfig cfg = config_;
  cfg.security = pki_->security("console");
  cfg.security.governance = (pki_->dir / "no_such_governance.p7s").string();
  try {
    (void)dds_config_xml(cfg);
    FAIL() << "accepted a missing governance file";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("security.governance"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no_such_governance.p7s"), std::string::npos) << e.what();
  }
  cfg.security = pki_->security("console");
  cfg.security.private_key.clear();
  EXPECT_THROW((void)dds_config_xml(cfg), std::invalid_argument);
}

}  // namespace
}  // namespace openmaster::link
