#include "liod/drivers/can/can_frame.hpp"

#include <linux/can/error.h>

#include <algorithm>

namespace liod::drivers::can {

namespace {
constexpr std::size_t kCtrlByte = 1;     // controller status bits (CAN_ERR_CRTL_*)
constexpr std::size_t kTxCountByte = 6;  // transmit error counter (CAN_ERR_CNT)
constexpr std::size_t kRxCountByte = 7;  // receive error counter
}  // namespace

bool same_content(const CanFrame& a, const CanFrame& b) {
  if (a.id != b.id || a.extended != b.extended || a.remote != b.remote || a.error != b.error ||
      a.dlc != b.dlc) {
    return false;
  }
  const std::size_t n = a.remote ? 0 : std::min<std::size_t>(a.dlc, kMaxDataLength);
  return std::equal(a.data.begin(), a.data.begin() + static_cast<std::ptrdiff_t>(n),
                    b.data.begin());
}

const char* to_string(CanBusState state) {
  switch (state) {
    case CanBusState::kErrorActive:
      return "error-active";
    case CanBusState::kErrorWarning:
      return "error-warning";
    case CanBusState::kErrorPassive:
      return "error-passive";
    case CanBusState::kBusOff:
      return "bus-off";
  }
  return "unknown";
}

CanErrorInfo interpret_error_frame(const CanFrame& frame) {
  CanErrorInfo info;
  if (!frame.error) return info;
  const std::uint32_t cls = frame.id;
  const std::uint8_t ctrl = frame.dlc > kCtrlByte ? frame.data[kCtrlByte] : std::uint8_t{0};
  info.tx_timeout = (cls & CAN_ERR_TX_TIMEOUT) != 0;
  info.lost_arbitration = (cls & CAN_ERR_LOSTARB) != 0;
  info.controller = (cls & CAN_ERR_CRTL) != 0;
  if (info.controller) {
    info.rx_overflow = (ctrl & CAN_ERR_CRTL_RX_OVERFLOW) != 0;
    info.tx_overflow = (ctrl & CAN_ERR_CRTL_TX_OVERFLOW) != 0;
    info.error_warning = (ctrl & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) != 0;
    info.error_passive = (ctrl & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    info.back_to_active = (ctrl & CAN_ERR_CRTL_ACTIVE) != 0;
  }
  info.protocol_violation = (cls & CAN_ERR_PROT) != 0;
  info.transceiver = (cls & CAN_ERR_TRX) != 0;
  info.no_ack = (cls & CAN_ERR_ACK) != 0;
  info.bus_off = (cls & CAN_ERR_BUSOFF) != 0;
  info.bus_error = (cls & CAN_ERR_BUSERROR) != 0;
  info.restarted = (cls & CAN_ERR_RESTARTED) != 0;
  info.has_counters = (cls & CAN_ERR_CNT) != 0 && frame.dlc > kRxCountByte;
  if (info.has_counters) {
    info.tx_error_count = frame.data[kTxCountByte];
    info.rx_error_count = frame.data[kRxCountByte];
  }
  return info;
}

CanBusState next_bus_state(CanBusState current, const CanErrorInfo& info) {
  if (info.bus_off) return CanBusState::kBusOff;
  if (info.restarted || info.back_to_active) return CanBusState::kErrorActive;
  if (info.error_passive) return CanBusState::kErrorPassive;
  if (info.error_warning) return CanBusState::kErrorWarning;
  return current;
}

CanFrame make_error_frame(CanBusState state, std::uint8_t tx_error_count,
                          std::uint8_t rx_error_count) {
  CanFrame f;
  f.error = true;
  f.extended = true;
  f.dlc = CAN_ERR_DLC;
  f.id = CAN_ERR_CNT;
  switch (state) {
    case CanBusState::kBusOff:
      f.id |= CAN_ERR_BUSOFF;
      break;
    case CanBusState::kErrorPassive:
      f.id |= CAN_ERR_CRTL;
      f.data[kCtrlByte] = CAN_ERR_CRTL_TX_PASSIVE;
      break;
    case CanBusState::kErrorWarning:
      f.id |= CAN_ERR_CRTL;
      f.data[kCtrlByte] = CAN_ERR_CRTL_TX_WARNING;
      break;
    case CanBusState::kErrorActive:
      f.id |= CAN_ERR_CRTL | CAN_ERR_RESTARTED;
      f.data[kCtrlByte] = CAN_ERR_CRTL_ACTIVE;
      break;
  }
  f.data[kTxCountByte] = tx_error_count;
  f.data[kRxCountByte] = rx_error_count;
  return f;
}

}  // namespace liod::drivers::can
