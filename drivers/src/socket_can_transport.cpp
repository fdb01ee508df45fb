#include "ferroclimb/drivers/socket_can_transport.h"

#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <utility>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

std::string errnoText(int error) {
  const char* symbol = strerrorname_np(error);
  return std::string(std::strerror(error)) + " (errno " + std::to_string(error) + " " +
         (symbol ? symbol : "?") + ")";
}

std::string interfaceLabel(const std::string& name) {
  return "SocketCAN interface \"" + name + "\"";
}

double monotonicNow_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

void setNonBlocking(int fd, const std::string& name) {
  const int flags = fcntl(fd, F_GETFL, 0);
  if (flags < 0 || fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
    const int error = errno;
    throw RunError(interfaceLabel(name) +
                   ": cannot make the socket non-blocking: " + errnoText(error));
  }
}

can_frame toKernel(const CanFrame& frame) {
  can_frame out{};
  out.can_id = frame.id | (frame.extended ? CAN_EFF_FLAG : 0u) | (frame.remote ? CAN_RTR_FLAG : 0u);
  out.len = frame.dlc;
  std::memcpy(out.data, frame.data.data(), frame.dlc);
  return out;
}

CanFrame fromKernel(const can_frame& in) {
  CanFrame out;
  out.error = (in.can_id & CAN_ERR_FLAG) != 0;
  out.extended = !out.error && (in.can_id & CAN_EFF_FLAG) != 0;
  out.remote = !out.error && (in.can_id & CAN_RTR_FLAG) != 0;
  if (out.error) {
    out.id = in.can_id & CAN_ERR_MASK;
  } else {
    out.id = in.can_id & (out.extended ? CAN_EFF_MASK : CAN_SFF_MASK);
  }
  out.dlc = in.len > CAN_MAX_DLEN ? CAN_MAX_DLEN : in.len;
  std::memcpy(out.data.data(), in.data, out.dlc);
  return out;
}

}  // namespace

SocketCanTransport::SocketCanTransport(int fd, std::string name,
                                       std::vector<CanFilter> user_filters)
    : fd_(fd), name_(std::move(name)), user_filters_(std::move(user_filters)) {}

SocketCanTransport::SocketCanTransport(const std::string& interface_name,
                                       const SocketCanOptions& options)
    : name_(interface_name) {
  if (interface_name.empty() || interface_name.size() >= IFNAMSIZ ||
      interface_name.find('/') != std::string::npos) {
    throw InputError(interfaceLabel(interface_name) + ": not a valid interface name (1 to " +
                     std::to_string(IFNAMSIZ - 1) + " characters, no '/')");
  }
  const int fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int error = errno;
    std::string hint;
    if (error == EAFNOSUPPORT) {
      hint = "; this kernel has no CAN support (load the can and can_raw modules)";
    } else if (error == EPERM || error == EACCES) {
      hint = "; raw CAN sockets need CAP_NET_RAW";
    }
    throw RunError(interfaceLabel(interface_name) +
                   ": socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: " + errnoText(error) + hint);
  }
  // A constructor that throws runs no destructor: every failure below closes the socket first.
  fd_ = fd;
  auto fail = [&](const std::string& what, int error, bool input_error) {
    ::close(fd_);
    fd_ = -1;
    const std::string message =
        interfaceLabel(interface_name) + ": " + what + ": " + errnoText(error);
    if (input_error) throw InputError(message);
    throw RunError(message);
  };

  const unsigned index = if_nametoindex(interface_name.c_str());
  if (index == 0) {
    fail("no such network interface (see `ip link show`)", errno, true);
  }
  if (!options.filters.empty()) {
    std::vector<can_filter> filters;
    for (const CanFilter& f : options.filters) {
      can_filter k{};
      k.can_id = f.id | (f.extended ? CAN_EFF_FLAG : 0u);
      k.can_mask = f.mask | CAN_EFF_FLAG | CAN_RTR_FLAG;  // width must match, data frames only
      filters.push_back(k);
    }
    if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(filters.size() * sizeof(can_filter))) < 0) {
      fail("setsockopt(CAN_RAW_FILTER) failed", errno, false);
    }
  }
  const can_err_mask_t error_mask = options.receive_error_frames ? CAN_ERR_MASK : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &error_mask, sizeof(error_mask)) < 0) {
    fail("setsockopt(CAN_RAW_ERR_FILTER) failed", errno, false);
  }
  const int own = options.receive_own_frames ? 1 : 0;
  if (setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &own, sizeof(own)) < 0) {
    fail("setsockopt(CAN_RAW_RECV_OWN_MSGS) failed", errno, false);
  }
  sockaddr_can address{};
  address.can_family = AF_CAN;
  address.can_ifindex = static_cast<int>(index);
  if (bind(fd_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) < 0) {
    fail("bind failed (is the interface up? `ip link set " + interface_name +
             " up type can bitrate 1000000`)",
         errno, false);
  }
  try {
    setNonBlocking(fd_, name_);
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
  user_error_frames_ = options.receive_error_frames;
}

SocketCanTransport SocketCanTransport::fromOpenFd(int fd, const std::string& name,
                                                  const SocketCanOptions& options) {
  if (fd < 0) {
    throw InputError(interfaceLabel(name) + ": invalid file descriptor " + std::to_string(fd));
  }
  try {
    setNonBlocking(fd, name);
  } catch (...) {
    ::close(fd);  // it owns fd from here on, also when it fails
    throw;
  }
  SocketCanTransport transport(fd, name, options.filters);
  transport.user_error_frames_ = options.receive_error_frames;
  return transport;
}

SocketCanTransport::SocketCanTransport(SocketCanTransport&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      name_(std::move(other.name_)),
      user_filters_(std::move(other.user_filters_)),
      user_error_frames_(other.user_error_frames_),
      last_errno_(other.last_errno_) {}

SocketCanTransport& SocketCanTransport::operator=(SocketCanTransport&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    name_ = std::move(other.name_);
    user_filters_ = std::move(other.user_filters_);
    user_error_frames_ = other.user_error_frames_;
    last_errno_ = other.last_errno_;
  }
  return *this;
}

SocketCanTransport::~SocketCanTransport() {
  if (fd_ >= 0) ::close(fd_);
}

bool SocketCanTransport::passes(const CanFrame& frame) const {
  if (frame.error) return user_error_frames_;
  if (user_filters_.empty()) return true;
  for (const CanFilter& filter : user_filters_) {
    if (filter.matches(frame)) return true;
  }
  return false;
}

CanIo SocketCanTransport::send(const CanFrame& frame) {
  if (fd_ < 0) return CanIo::kDown;
  if (!frame.valid()) return CanIo::kInvalidFrame;
  const can_frame out = toKernel(frame);
  const ssize_t n = ::send(fd_, &out, sizeof(out), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof(out))) return CanIo::kOk;
  if (n < 0) {
    last_errno_ = errno;
    if (last_errno_ == EAGAIN || last_errno_ == EWOULDBLOCK || last_errno_ == ENOBUFS) {
      return CanIo::kQueueFull;
    }
    return CanIo::kDown;
  }
  last_errno_ = EIO;
  return CanIo::kDown;
}

CanIo SocketCanTransport::receive(CanFrame* frame, double timeout_s) {
  if (fd_ < 0) return CanIo::kDown;
  const double deadline_s = timeout_s > 0.0 ? monotonicNow_s() + timeout_s : 0.0;
  for (;;) {
    can_frame in{};
    const ssize_t n = ::recv(fd_, &in, sizeof(in), MSG_DONTWAIT);
    if (n == static_cast<ssize_t>(sizeof(in))) {
      const CanFrame received = fromKernel(in);
      if (passes(received)) {
        *frame = received;
        return received.error ? CanIo::kErrorFrame : CanIo::kOk;
      }
      continue;  // filtered out in user space: look for the next one
    }
    if (n == 0) {  // peer closed (socketpair) or interface gone
      last_errno_ = ECONNRESET;
      return CanIo::kDown;
    }
    if (n > 0) return CanIo::kMalformed;  // a record of another size (CAN FD, foreign data)
    const int error = errno;
    if (error == EINTR) continue;
    if (error != EAGAIN && error != EWOULDBLOCK) {
      last_errno_ = error;
      return CanIo::kDown;
    }
    const double remaining_s = timeout_s > 0.0 ? deadline_s - monotonicNow_s() : 0.0;
    if (remaining_s <= 0.0) return CanIo::kTimeout;
    pollfd descriptor{fd_, POLLIN, 0};
    timespec wait{};
    wait.tv_sec = static_cast<time_t>(remaining_s);
    wait.tv_nsec = static_cast<long>((remaining_s - std::floor(remaining_s)) * 1e9);
    const int ready = ppoll(&descriptor, 1, &wait, nullptr);
    if (ready < 0) {
      if (errno == EINTR) continue;
      last_errno_ = errno;
      return CanIo::kDown;
    }
    if (ready == 0) return CanIo::kTimeout;
    if ((descriptor.revents & POLLIN) == 0 && (descriptor.revents & (POLLHUP | POLLERR))) {
      last_errno_ = ECONNRESET;
      return CanIo::kDown;
    }
  }
}

}  // namespace ferroclimb
