#pragma once
// SocketCanTransport: CanTransport over a Linux SocketCAN raw socket (PF_CAN, SOCK_RAW, CAN_RAW)
// bound to one interface (can0, vcan0, ...), with kernel acceptance filters, error frames and a
// poll-based receive. The same fd path runs on any descriptor that carries struct can_frame
// records, which is how it is tested on machines without CAN (a SOCK_SEQPACKET socketpair).

#include <string>
#include <vector>

#include "ferroclimb/drivers/can_frame.h"
#include "ferroclimb/drivers/can_transport.h"

namespace ferroclimb {

struct SocketCanOptions {
  /// Frames to receive; empty receives every data frame.
  std::vector<CanFilter> filters;
  /// Receive the controller's error frames (bus off, error passive, overflow, ...) as
  /// CanIo::kErrorFrame.
  bool receive_error_frames = true;
  /// Also receive the frames this socket sent (off: only other nodes' and other sockets' frames).
  bool receive_own_frames = false;
};

class SocketCanTransport : public CanTransport {
 public:
  /// Opens a raw CAN socket bound to `interface_name`. Throws InputError when the name is not a
  /// valid interface name or names no interface, RunError when the kernel refuses (no CAN support,
  /// interface down, no permission); the message names the interface and the errno.
  explicit SocketCanTransport(const std::string& interface_name,
                              const SocketCanOptions& options = {});
  /// Takes ownership of `fd`, an open descriptor whose records are struct can_frame (a bound
  /// CAN_RAW socket, or one end of socketpair(AF_UNIX, SOCK_SEQPACKET)). `options.filters` are then
  /// applied in user space. Throws InputError if fd is negative.
  static SocketCanTransport fromOpenFd(int fd, const std::string& name,
                                       const SocketCanOptions& options = {});

  SocketCanTransport(SocketCanTransport&& other) noexcept;
  SocketCanTransport& operator=(SocketCanTransport&& other) noexcept;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;
  ~SocketCanTransport() override;

  CanIo send(const CanFrame& frame) override;
  CanIo receive(CanFrame* frame, double timeout_s) override;
  const char* name() const override { return name_.c_str(); }

  int fd() const { return fd_; }
  /// errno of the last failed system call in send()/receive(), 0 if none.
  int lastErrno() const { return last_errno_; }

 private:
  SocketCanTransport(int fd, std::string name, std::vector<CanFilter> user_filters);
  bool passes(const CanFrame& frame) const;

  int fd_ = -1;
  std::string name_;
  std::vector<CanFilter> user_filters_;  ///< applied in user space (fd not a CAN socket)
  bool user_error_frames_ = true;
  int last_errno_ = 0;
};

}  // namespace ferroclimb
