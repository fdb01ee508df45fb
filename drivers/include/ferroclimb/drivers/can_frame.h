#pragma once
// CanFrame: one classic CAN 2.0 frame (11-bit or 29-bit identifier, up to 8 data bytes) as a plain
// value, independent of the Linux headers, plus CanFilter, an acceptance filter on identifiers.

#include <array>
#include <cstdint>

namespace ferroclimb {

constexpr std::uint32_t kCanStandardIdMask = 0x7FFu;       ///< 11-bit identifiers
constexpr std::uint32_t kCanExtendedIdMask = 0x1FFFFFFFu;  ///< 29-bit identifiers
constexpr int kCanMaxDataBytes = 8;

struct CanFrame {
  /// The identifier without flag bits. For an error frame: the error classes (CAN_ERR_* of
  /// <linux/can/error.h>), with the details in data.
  std::uint32_t id = 0;
  bool extended = false;  ///< 29-bit identifier
  bool remote = false;    ///< remote transmission request (no data)
  bool error = false;     ///< error frame reported by the CAN controller, not a bus message
  std::uint8_t dlc = 0;   ///< number of data bytes, 0..8
  std::array<std::uint8_t, kCanMaxDataBytes> data{};

  /// A data frame the bus can carry: identifier within its width, dlc <= 8, not an error frame.
  bool valid() const {
    return !error && dlc <= kCanMaxDataBytes &&
           id <= (extended ? kCanExtendedIdMask : kCanStandardIdMask);
  }
};

/// Frames compare equal when identifier, flags, dlc and the first dlc data bytes agree.
inline bool operator==(const CanFrame& a, const CanFrame& b) {
  if (a.id != b.id || a.extended != b.extended || a.remote != b.remote || a.error != b.error ||
      a.dlc != b.dlc) {
    return false;
  }
  for (int i = 0; i < a.dlc && i < kCanMaxDataBytes; ++i) {
    if (a.data[i] != b.data[i]) return false;
  }
  return true;
}
inline bool operator!=(const CanFrame& a, const CanFrame& b) { return !(a == b); }

/// Acceptance filter, as SocketCAN's struct can_filter: a frame passes when it has the same
/// identifier width and (frame.id & mask) == (id & mask).
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
  bool extended = false;

  bool matches(const CanFrame& frame) const {
    return !frame.error && frame.extended == extended && (frame.id & mask) == (id & mask);
  }
};

}  // namespace ferroclimb
