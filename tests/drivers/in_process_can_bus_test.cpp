#include "ferroclimb/drivers/in_process_can_bus.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

CanFrame frameWithId(std::uint32_t id, std::uint8_t value = 0) {
  CanFrame frame;
  frame.id = id;
  frame.dlc = 2;
  frame.data[0] = value;
  frame.data[1] = static_cast<std::uint8_t>(~value);
  return frame;
}

int drain(CanTransport& endpoint, std::vector<CanFrame>* frames = nullptr) {
  int count = 0;
  CanFrame frame;
  while (endpoint.receive(&frame, 0.0) == CanIo::kOk) {
    ++count;
    if (frames) frames->push_back(frame);
  }
  return count;
}

TEST(InProcessCanBus, BroadcastsToEveryOtherEndpointButNotTheSender) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto a = bus.connect("a");
  auto b = bus.connect("b");
  auto c = bus.connect("c");
  ASSERT_EQ(a->send(frameWithId(0x10, 7)), CanIo::kOk);
  CanFrame got;
  ASSERT_EQ(b->receive(&got, 0.0), CanIo::kOk);
  EXPECT_EQ(got, frameWithId(0x10, 7));
  ASSERT_EQ(c->receive(&got, 0.0), CanIo::kOk);
  EXPECT_EQ(got, frameWithId(0x10, 7));
  EXPECT_EQ(a->receive(&got, 0.0), CanIo::kTimeout);
  EXPECT_STREQ(b->name(), "b");
  EXPECT_EQ(bus.statistics().delivered, 2u);
}

TEST(InProcessCanBus, FramesArriveInOrderAndFiltersSelectThem) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto states = bus.connect("states", {CanFilter{0x200, 0x700, false}});
  auto all = bus.connect("all");
  for (std::uint32_t id : {0x101u, 0x201u, 0x202u, 0x301u}) sender->send(frameWithId(id));
  std::vector<CanFrame> got;
  EXPECT_EQ(drain(*states, &got), 2);
  EXPECT_EQ(got[0].id, 0x201u);
  EXPECT_EQ(got[1].id, 0x202u);
  got.clear();
  EXPECT_EQ(drain(*all, &got), 4);
  EXPECT_EQ(got[3].id, 0x301u);
}

TEST(InProcessCanBus, DropsTheNthMatchingFrame) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto receiver = bus.connect("receiver");
  CanFaultInjection faults;
  faults.match_all = false;
  faults.filter = CanFilter{0x205, 0x7FF, false};
  faults.drop_first = 2;
  faults.drop_count = 2;
  bus.setFaults(faults);
  for (int i = 0; i < 5; ++i) {
    sender->send(frameWithId(0x205, static_cast<std::uint8_t>(i)));
    sender->send(frameWithId(0x206, static_cast<std::uint8_t>(i)));
  }
  std::vector<CanFrame> got;
  drain(*receiver, &got);
  std::vector<int> values_205;
  int count_206 = 0;
  for (const CanFrame& f : got) {
    if (f.id == 0x205) values_205.push_back(f.data[0]);
    if (f.id == 0x206) ++count_206;
  }
  EXPECT_EQ(values_205, (std::vector<int>{0, 3, 4}));  // the 2nd and 3rd were dropped
  EXPECT_EQ(count_206, 5);
  EXPECT_EQ(bus.statistics().dropped, 2u);
}

TEST(InProcessCanBus, DropFractionIsSeededAndNearTheFraction) {
  ManualClock clock;
  auto run = [&](std::uint32_t seed) {
    InProcessCanBus bus(clock);
    auto sender = bus.connect("sender");
    auto receiver = bus.connect("receiver", {}, 4096);
    CanFaultInjection faults;
    faults.drop_fraction = 0.3;
    faults.seed = seed;
    bus.setFaults(faults);
    std::vector<int> kept;
    for (int i = 0; i < 2000; ++i) {
      sender->send(frameWithId(0x10, static_cast<std::uint8_t>(i)));
      CanFrame got;
      if (receiver->receive(&got, 0.0) == CanIo::kOk) kept.push_back(i);
    }
    return kept;
  };
  const std::vector<int> first = run(42);
  EXPECT_EQ(run(42), first);
  EXPECT_NE(run(43), first);
  const double dropped = 1.0 - static_cast<double>(first.size()) / 2000.0;
  EXPECT_GT(dropped, 0.25);
  EXPECT_LT(dropped, 0.35);
}

TEST(InProcessCanBus, DelayedFramesArriveWhenTheClockHasPassed) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto receiver = bus.connect("receiver");
  CanFaultInjection faults;
  faults.delay_s = 0.01;
  bus.setFaults(faults);
  sender->send(frameWithId(0x1, 1));
  clock.advance(0.005);
  sender->send(frameWithId(0x1, 2));
  CanFrame got;
  EXPECT_EQ(receiver->receive(&got, 0.0), CanIo::kTimeout);
  clock.advance(0.005);
  ASSERT_EQ(receiver->receive(&got, 0.0), CanIo::kOk);
  EXPECT_EQ(got.data[0], 1);
  EXPECT_EQ(receiver->receive(&got, 0.0), CanIo::kTimeout);
  clock.advance(0.005);
  ASSERT_EQ(receiver->receive(&got, 0.0), CanIo::kOk);
  EXPECT_EQ(got.data[0], 2);
  EXPECT_EQ(bus.statistics().delayed, 2u);
}

TEST(InProcessCanBus, CorruptionFlipsExactlyOneDataBit) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto receiver = bus.connect("receiver");
  CanFaultInjection faults;
  faults.corrupt_fraction = 1.0;
  bus.setFaults(faults);
  for (int i = 0; i < 200; ++i) {
    const CanFrame sent = frameWithId(0x30, static_cast<std::uint8_t>(i));
    sender->send(sent);
    CanFrame got;
    ASSERT_EQ(receiver->receive(&got, 0.0), CanIo::kOk);
    EXPECT_EQ(got.id, sent.id);
    EXPECT_EQ(got.dlc, sent.dlc);
    int flipped = 0;
    for (int b = 0; b < sent.dlc; ++b) flipped += __builtin_popcount(got.data[b] ^ sent.data[b]);
    EXPECT_EQ(flipped, 1);
  }
}

TEST(InProcessCanBus, AFullQueueLosesFramesWithoutBlockingTheSender) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto slow = bus.connect("slow", {}, 4);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(sender->send(frameWithId(0x40)), CanIo::kOk);
  EXPECT_EQ(drain(*slow), 4);
  EXPECT_EQ(bus.statistics().overflowed, 6u);
}

TEST(InProcessCanBus, InvalidFramesAndBadSizesAreRejected) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  CanFrame frame = frameWithId(0x800);
  EXPECT_EQ(sender->send(frame), CanIo::kInvalidFrame);
  frame = frameWithId(0x10);
  frame.dlc = 9;
  EXPECT_EQ(sender->send(frame), CanIo::kInvalidFrame);
  EXPECT_THROW(bus.connect("zero", {}, 0), InputError);
  EXPECT_THROW(InProcessCanBus(clock, 0), InputError);
}

TEST(InProcessCanBus, ReceiveWaitsForAFrameFromAnotherThread) {
  SteadyClock clock;
  InProcessCanBus bus(clock);
  auto sender = bus.connect("sender");
  auto receiver = bus.connect("receiver");
  std::thread thread([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    sender->send(frameWithId(0x55));
  });
  CanFrame got;
  EXPECT_EQ(receiver->receive(&got, 5.0), CanIo::kOk);
  EXPECT_EQ(got.id, 0x55u);
  thread.join();
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(receiver->receive(&got, 0.03), CanIo::kTimeout);
  EXPECT_GE(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 0.025);
}

TEST(InProcessCanBus, AnEndpointCanLeaveWhileOthersKeepTalking) {
  ManualClock clock;
  InProcessCanBus bus(clock);
  auto a = bus.connect("a");
  auto b = bus.connect("b");
  {
    auto gone = bus.connect("gone");
    a->send(frameWithId(0x1));
  }
  a->send(frameWithId(0x2));
  EXPECT_EQ(drain(*b), 2);
}

}  // namespace
}  // namespace ferroclimb
