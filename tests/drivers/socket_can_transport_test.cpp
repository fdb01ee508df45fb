#include "ferroclimb/drivers/socket_can_transport.h"

#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

// Two connected descriptors carrying struct can_frame records, as a CAN_RAW socket does.
struct SocketPair {
  SocketPair() {
    int fds[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET, 0, fds) != 0) {
      ADD_FAILURE() << "socketpair failed: " << std::strerror(errno);
      return;
    }
    a = fds[0];
    b = fds[1];
  }
  int a = -1;
  int b = -1;
};

CanFrame makeFrame(std::uint32_t id, bool extended, std::uint8_t dlc, std::uint8_t first) {
  CanFrame frame;
  frame.id = id;
  frame.extended = extended;
  frame.dlc = dlc;
  for (int i = 0; i < dlc; ++i) frame.data[i] = static_cast<std::uint8_t>(first + i);
  return frame;
}

TEST(SocketCanTransport, OpeningAnInterfaceThatCannotBeOpenedNamesItAndTheErrno) {
  try {
    SocketCanTransport transport("fcnocan0");
    FAIL() << "opened an interface that does not exist";
  } catch (const InputError& e) {  // a kernel with CAN: no such interface
    EXPECT_NE(std::string(e.what()).find("\"fcnocan0\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("errno"), std::string::npos) << e.what();
  } catch (const RunError& e) {  // a kernel without CAN: the socket itself fails
    RecordProperty("message", e.what());
    EXPECT_NE(std::string(e.what()).find("\"fcnocan0\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("errno"), std::string::npos) << e.what();
  }
}

TEST(SocketCanTransport, InvalidInterfaceNamesAreInputErrors) {
  EXPECT_THROW(SocketCanTransport(""), InputError);
  EXPECT_THROW(SocketCanTransport("a_name_longer_than_ifnamsiz"), InputError);
  EXPECT_THROW(SocketCanTransport("can/0"), InputError);
  EXPECT_THROW(SocketCanTransport::fromOpenFd(-1, "none"), InputError);
}

TEST(SocketCanTransport, CarriesFramesOverAnFdByteExactly) {
  SocketPair pair;
  SocketCanTransport a = SocketCanTransport::fromOpenFd(pair.a, "pair-a");
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b");
  const CanFrame frames[] = {makeFrame(0x123, false, 8, 1), makeFrame(0x1ABCDEF0, true, 3, 9),
                             makeFrame(0x7FF, false, 0, 0)};
  for (const CanFrame& frame : frames) ASSERT_EQ(a.send(frame), CanIo::kOk);
  CanFrame remote = makeFrame(0x42, false, 0, 0);
  remote.remote = true;
  ASSERT_EQ(a.send(remote), CanIo::kOk);
  for (const CanFrame& frame : frames) {
    CanFrame got;
    ASSERT_EQ(b.receive(&got, 1.0), CanIo::kOk);
    EXPECT_EQ(got, frame);
  }
  CanFrame got;
  ASSERT_EQ(b.receive(&got, 1.0), CanIo::kOk);
  EXPECT_TRUE(got.remote);
  EXPECT_EQ(got.id, 0x42u);

  // On the wire it is the kernel's struct can_frame: flags in can_id, 16 bytes.
  ASSERT_EQ(b.send(makeFrame(0x1ABCDEF0, true, 2, 0xAA)), CanIo::kOk);
  can_frame raw{};
  ASSERT_EQ(::recv(pair.a, &raw, sizeof(raw), 0), static_cast<ssize_t>(sizeof(can_frame)));
  EXPECT_EQ(sizeof(can_frame), 16u);
  EXPECT_EQ(raw.can_id, 0x1ABCDEF0u | CAN_EFF_FLAG);
  EXPECT_EQ(raw.len, 2);
  EXPECT_EQ(raw.data[0], 0xAA);
  EXPECT_EQ(raw.data[1], 0xAB);
}

TEST(SocketCanTransport, ReceiveTimesOutWhenNothingArrives) {
  SocketPair pair;
  SocketCanTransport a = SocketCanTransport::fromOpenFd(pair.a, "pair-a");
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b");
  CanFrame got;
  EXPECT_EQ(b.receive(&got, 0.0), CanIo::kTimeout);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(b.receive(&got, 0.05), CanIo::kTimeout);
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(waited_s, 0.045);  // it did wait rather than return at once
}

TEST(SocketCanTransport, ReceiveWakesWhenAFrameArrives) {
  SocketPair pair;
  SocketCanTransport a = SocketCanTransport::fromOpenFd(pair.a, "pair-a");
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b");
  std::thread sender([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    a.send(makeFrame(0x10, false, 1, 5));
  });
  CanFrame got;
  EXPECT_EQ(b.receive(&got, 5.0), CanIo::kOk);
  EXPECT_EQ(got.id, 0x10u);
  sender.join();
}

TEST(SocketCanTransport, ErrorFramesAreReported) {
  SocketPair pair;
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b");
  can_frame raw{};
  raw.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  raw.len = CAN_ERR_DLC;
  ASSERT_EQ(::send(pair.a, &raw, sizeof(raw), 0), static_cast<ssize_t>(sizeof(raw)));
  CanFrame got;
  ASSERT_EQ(b.receive(&got, 1.0), CanIo::kErrorFrame);
  EXPECT_TRUE(got.error);
  EXPECT_EQ(got.id, CAN_ERR_BUSOFF);

  SocketCanOptions quiet;
  quiet.receive_error_frames = false;
  SocketPair other;
  SocketCanTransport c = SocketCanTransport::fromOpenFd(other.b, "pair-c", quiet);
  ASSERT_EQ(::send(other.a, &raw, sizeof(raw), 0), static_cast<ssize_t>(sizeof(raw)));
  EXPECT_EQ(c.receive(&got, 0.01), CanIo::kTimeout);
  ::close(other.a);
  ::close(pair.a);
}

TEST(SocketCanTransport, FiltersKeepOnlyMatchingFrames) {
  SocketPair pair;
  SocketCanOptions options;
  options.filters = {CanFilter{0x200, 0x700, false}};
  SocketCanTransport a = SocketCanTransport::fromOpenFd(pair.a, "pair-a");
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b", options);
  a.send(makeFrame(0x105, false, 1, 0));
  a.send(makeFrame(0x205, true, 1, 0));  // extended: other width
  a.send(makeFrame(0x20A, false, 1, 0));
  CanFrame got;
  ASSERT_EQ(b.receive(&got, 1.0), CanIo::kOk);
  EXPECT_EQ(got.id, 0x20Au);
  EXPECT_FALSE(got.extended);
  EXPECT_EQ(b.receive(&got, 0.0), CanIo::kTimeout);
}

TEST(SocketCanTransport, MalformedRecordsInvalidFramesAndAClosedPeerAreReported) {
  SocketPair pair;
  SocketCanTransport a = SocketCanTransport::fromOpenFd(pair.a, "pair-a");
  SocketCanTransport b = SocketCanTransport::fromOpenFd(pair.b, "pair-b");
  const char junk[5] = {1, 2, 3, 4, 5};
  ASSERT_EQ(::send(pair.a, junk, sizeof(junk), 0), 5);
  CanFrame got;
  EXPECT_EQ(b.receive(&got, 1.0), CanIo::kMalformed);

  CanFrame too_long = makeFrame(0x10, false, 0, 0);
  too_long.dlc = 9;
  EXPECT_EQ(a.send(too_long), CanIo::kInvalidFrame);
  EXPECT_EQ(a.send(makeFrame(0x800, false, 0, 0)), CanIo::kInvalidFrame);  // 12-bit id

  { SocketCanTransport closing = std::move(a); }  // closes pair.a
  EXPECT_EQ(b.receive(&got, 1.0), CanIo::kDown);
  EXPECT_EQ(b.send(makeFrame(0x10, false, 0, 0)), CanIo::kDown);
  EXPECT_NE(b.lastErrno(), 0);
}

TEST(SocketCanTransport, RoundTripOnVcan0WhereTheKernelHasCan) {
  const int probe = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (probe < 0) {
    GTEST_SKIP() << "this kernel has no SocketCAN: socket(PF_CAN, SOCK_RAW, CAN_RAW) failed with "
                 << std::strerror(errno) << " (errno " << errno << ")";
  }
  ::close(probe);
  if (if_nametoindex("vcan0") == 0) {
    GTEST_SKIP() << "no vcan0 interface (ip link add vcan0 type vcan && ip link set vcan0 up)";
  }
  SocketCanTransport a("vcan0");
  SocketCanTransport b("vcan0");
  const CanFrame frame = makeFrame(0x1ABCDE, true, 8, 3);
  ASSERT_EQ(a.send(frame), CanIo::kOk);
  CanFrame got;
  ASSERT_EQ(b.receive(&got, 1.0), CanIo::kOk);
  EXPECT_EQ(got, frame);
  EXPECT_EQ(a.receive(&got, 0.05), CanIo::kTimeout);  // own frames off by default
}

}  // namespace
}  // namespace ferroclimb
