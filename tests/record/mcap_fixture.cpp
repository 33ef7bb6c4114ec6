#include "mcap_fixture.hpp"

#include <unistd.h>

#include <atomic>
#include <cmath>

#include "record/ros_msgs.hpp"

namespace openmaster::record::test {

std::filesystem::path temp_path(const std::string& stem) {
  static std::atomic<int> counter{0};
  return std::filesystem::temp_directory_path() /
         ("openmaster_" + stem + "_" + std::to_string(::getpid()) + "_" +
          std::to_string(counter.fetch_add(1)) + ".mcap");
}

SchemaCatalogue test_catalogue() {
  auto cat = SchemaCatalogue::standard();
  cat.add("openmaster_msgs/MasterState",
          "int64 stamp_ns\nuint32 seq\nuint8 side\nuint8 clutch\nuint8 flags\nuint8 version\n"
          "float64[3] position\nfloat64[4] orientation\nfloat64[2] wrist\nfloat64 grasp\n");
  return cat;
}

WrittenSession write_session(const std::filesystem::path& path, double seconds,
                             McapWriterOptions options) {
  WrittenSession s;
  s.path = path;
  const auto cat = test_catalogue();
  McapWriter w(path, options);
  w.add_metadata("session", {{"scenario", "bench"}, {"seed", "42"}});
  struct Ch {
    std::string topic, type;
  };
  const std::vector<Ch> chans = {
      {"/right/measured_cp", "geometry_msgs/PoseStamped"},
      {"/left/measured_cp", "geometry_msgs/PoseStamped"},
      {"/right/measured_js", "sensor_msgs/JointState"},
      {"/left/measured_js", "sensor_msgs/JointState"},
      {"/right/clutch", "sensor_msgs/Joy"},
      {"/right/master_state", "openmaster_msgs/MasterState"},
      {"/left/master_state", "openmaster_msgs/MasterState"},
      {"/right/wrist/measured_js", "sensor_msgs/JointState"},
  };
  for (const auto& c : chans) {
    const uint16_t id = w.add_ros2_channel(c.topic, c.type, cat);
    s.topics.push_back(c.topic);
    (void)id;
  }
  const int steps = static_cast<int>(std::lround(seconds * 200.0));
  const int64_t t0 = 1'700'000'000'000'000'000;  // Unix-epoch ns
  for (int k = 0; k < steps; ++k) {
    const int64_t t = t0 + int64_t{k} * 5'000'000;
    const double ph = 0.01 * k;
    for (uint16_t ch = 1; ch <= chans.size(); ++ch) {
      std::vector<uint8_t> bytes;
      const std::string& type = chans[ch - 1].type;
      if (type == "geometry_msgs/PoseStamped") {
        ros::PoseStamped m;
        m.header = {ros::Time::from_ns(t), "W"};
        m.position_m = {std::sin(ph), std::cos(ph), 0.1 * ch};
        bytes = ros::encode_message(m);
      } else if (type == "sensor_msgs/JointState") {
        ros::JointState m;
        m.header = {ros::Time::from_ns(t), ""};
        const int n = ch == 8 ? 2 : 6;
        for (int j = 0; j < n; ++j) {
          m.name.push_back("joint" + std::to_string(j + 1));
          m.position.push_back(std::sin(ph + j));
          m.velocity.push_back(std::cos(ph + j));
          m.effort.push_back(0.01 * k);
        }
        bytes = ros::encode_message(m);
      } else if (type == "sensor_msgs/Joy") {
        ros::Joy m;
        m.header.stamp = ros::Time::from_ns(t);
        m.buttons = {(k / 300) % 2};
        bytes = ros::encode_message(m);
      } else {
        link::MasterState m;
        m.stamp_ns = t;
        m.seq = static_cast<uint32_t>(k);
        m.side = ch == 6 ? link::Side::kRight : link::Side::kLeft;
        m.position_W_m = {ph, -ph, 0.5};
        m.grasp = 0.5 + 0.5 * std::sin(ph);
        bytes = ros::encode_message(m);
      }
      const uint64_t log = static_cast<uint64_t>(t) + ch * 1000;  // distinct per channel
      McapMessage msg{ch, static_cast<uint32_t>(k), log, static_cast<uint64_t>(t), bytes};
      w.write(msg);
      if (w.statistics().chunk_count != s.chunks.size()) s.chunks.push_back(w.last_chunk_index());
      s.messages.push_back({ch, msg.sequence, msg.log_time_ns, msg.publish_time_ns, bytes});
    }
  }
  w.close();
  if (w.statistics().chunk_count != s.chunks.size()) s.chunks.push_back(w.last_chunk_index());
  s.statistics = w.statistics();
  return s;
}

}  // namespace openmaster::record::test
