// Replays every seed of the device decoders' fuzz/corpus/<target>/ through the harnesses the
// libFuzzer targets use (fuzz/fuzz_harness.hpp), via the shared runner fuzz/corpus_replay.hpp,
// and sweeps every short input through them.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <utility>
#include <vector>

#include "corpus_replay.hpp"
#include "fuzz_harness.hpp"

namespace openmaster::fuzz {
namespace {

TEST(FuzzCorpus, PiperFeedback) {
  EXPECT_GE(replay_corpus("piper_feedback", &run_piper_feedback), 5U);
}
TEST(FuzzCorpus, Mf4005Reply) { EXPECT_GE(replay_corpus("mf4005_reply", &run_mf4005_reply), 5U); }
TEST(FuzzCorpus, GraspLine) { EXPECT_GE(replay_corpus("grasp_line", &run_grasp_line), 5U); }
TEST(FuzzCorpus, SlcanLine) { EXPECT_GE(replay_corpus("slcan_line", &run_slcan_line), 5U); }
TEST(FuzzCorpus, Evdev) { EXPECT_GE(replay_corpus("evdev", &run_evdev), 5U); }
TEST(FuzzCorpus, CanErrorFrame) {
  EXPECT_GE(replay_corpus("can_error_frame", &run_can_error_frame), 5U);
}

TEST(FuzzCorpus, HarnessesSurviveEveryShortInput) {
  // Every input of length 0, 1 and 2 (1 + 256 + 65 536), then single-record inputs of each
  // format swept over 16 byte values: a CAN record with 0…8 data bytes (3…11 bytes), a SocketCAN
  // error-frame record (13 bytes) and one struct input_event. A violated invariant aborts
  // (check() in fuzz_harness.hpp); every harness must return 0 on every input.
  const std::array<Harness, 6> harnesses{&run_piper_feedback,  &run_mf4005_reply,
                                         &run_grasp_line,      &run_evdev,
                                         &run_can_error_frame, &run_slcan_line};
  std::vector<uint8_t> buf(devices::EvdevDecoder::kRecordSize, 0);
  uint64_t inputs = 0, nonzero = 0;
  auto run_all = [&](std::size_t len) {
    ++inputs;
    for (Harness h : harnesses) nonzero += h(buf.data(), len) != 0 ? 1 : 0;
  };
  run_all(0);
  for (int a = 0; a < 256; ++a) {
    buf[0] = static_cast<uint8_t>(a);
    run_all(1);
    for (int b = 0; b < 256; ++b) {
      buf[1] = static_cast<uint8_t>(b);
      run_all(2);
    }
  }
  std::vector<std::size_t> record_sizes;
  for (std::size_t len = 3; len <= 11; ++len) record_sizes.push_back(len);
  record_sizes.push_back(13);
  record_sizes.push_back(devices::EvdevDecoder::kRecordSize);
  for (const std::size_t len : record_sizes) {
    for (int v = 0; v < 256; v += 17) {
      std::fill(buf.begin(), buf.end(), static_cast<uint8_t>(v));
      run_all(len);
    }
  }
  EXPECT_EQ(inputs, 1U + 256U + 65536U + record_sizes.size() * 16U);
  EXPECT_EQ(nonzero, 0U);
}

TEST(FuzzCorpus, EvdevHarnessAgreesWithTheRecordsOnAKnownStream) {
  // A hand-built stream of key 30 (the harness takes the key code from the first byte, here the
  // low byte of the first record's tv_sec): press, autorepeat, release, another key, a malformed
  // value, SYN_DROPPED, press, and a trailing half record. The harness replays it at its data-
  // driven split points and aborts unless the decoder reports what the records say.
  auto rec = [](int64_t sec, int64_t usec, uint16_t type, uint16_t code, int32_t value) {
    struct input_event ev {};
    ev.input_event_sec = sec;
    ev.input_event_usec = usec;
    ev.type = type;
    ev.code = code;
    ev.value = value;
    return ev;
  };
  const std::array<struct input_event, 7> events{
      rec(30, 500'000, EV_KEY, 30, 1), rec(30, 600'000, EV_KEY, 30, 2),
      rec(31, 0, EV_KEY, 30, 0),       rec(31, 100, EV_KEY, 31, 1),
      rec(31, 200, EV_KEY, 30, 7),     rec(31, 300, EV_SYN, SYN_DROPPED, 0),
      rec(32, 0, EV_KEY, 30, 1)};
  std::vector<uint8_t> bytes(events.size() * sizeof(struct input_event) + 10, 0xAB);
  std::memcpy(bytes.data(), events.data(), events.size() * sizeof(struct input_event));
  ASSERT_EQ(bytes[0], 30);
  EXPECT_EQ(run_evdev(bytes.data(), bytes.size()), 0);
  // The same stream through the decoder directly, in one piece: the levels the harness checked.
  devices::EvdevDecoder d(30);
  std::vector<std::pair<bool, int64_t>> got;
  int dropped = 0;
  d.feed(
      bytes.data(), bytes.size(),
      [&](const devices::EvdevKeyEvent& e) { got.emplace_back(e.pressed, e.event_time_ns); },
      [&] { ++dropped; });
  EXPECT_EQ(got, (std::vector<std::pair<bool, int64_t>>{
                     {true, 30'500'000'000}, {false, 31'000'000'000}, {true, 32'000'000'000}}));
  EXPECT_EQ(dropped, 1);
  EXPECT_EQ(d.counters().malformed, 1U);
  EXPECT_EQ(d.counters().ignored, 2U);  // the autorepeat and key 31
}

}  // namespace
}  // namespace openmaster::fuzz
