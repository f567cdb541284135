#include "src/falcon/packet.hpp"

#include <algorithm>
#include <cstring>

namespace pcnl::falcon {

namespace {

void put16(std::uint8_t* p, int v) {
  const auto u = static_cast<std::uint16_t>(v);
  for (int k = 0; k < 4; ++k) p[k] = static_cast<std::uint8_t>(0x41 + ((u >> (4 * k)) & 0xF));
}

std::int16_t get16(const std::uint8_t* p) {
  std::uint16_t u = 0;
  for (int k = 0; k < 4; ++k) u = static_cast<std::uint16_t>(u | (((p[k] - 0x41) & 0xF) << (4 * k)));
  return static_cast<std::int16_t>(u);
}

bool framed(const Packet& p) { return p[0] == '<' && p[15] == '>'; }

}  // namespace

Packet encode_command(const Command& c) noexcept {
  Packet p;
  p[0] = '<';
  for (int i = 0; i < 3; ++i) put16(&p[1 + 4 * i], std::clamp(c.motor[i], -kMaxCommand, kMaxCommand));
  p[13] = static_cast<std::uint8_t>(0x41 + ((c.leds & 0x0E) | (c.homing ? kHomingBit : 0)));
  p[14] = 'A';
  p[15] = '>';
  return p;
}

bool decode_command(const Packet& p, Command& out) noexcept {
  if (!framed(p)) return false;
  for (int i = 0; i < 3; ++i) out.motor[i] = get16(&p[1 + 4 * i]);
  const int v = (p[13] - 0x41) & 0xFF;
  out.homing = (v & kHomingBit) != 0;
  out.leds = static_cast<std::uint8_t>(v & 0x0E);
  return true;
}

Packet encode_status(const Status& s) noexcept {
  Packet p;
  p[0] = '<';
  for (int i = 0; i < 3; ++i) put16(&p[1 + 4 * i], s.encoder[i]);
  p[13] = static_cast<std::uint8_t>(0x41 + (((s.homed & 7) << 4) | (s.buttons & 0xF)));
  p[14] = 'A';
  p[15] = '>';
  return p;
}

bool decode_status(const Packet& p, Status& out) noexcept {
  if (!framed(p)) return false;
  for (int i = 0; i < 3; ++i) out.encoder[i] = get16(&p[1 + 4 * i]);
  const int v = (p[13] - 0x41) & 0xFF;  // the full byte: homed flags sit above the nibble
  out.buttons = static_cast<std::uint8_t>(v & 0xF);
  out.homed = static_cast<std::uint8_t>((v >> 4) & 7);
  return true;
}

void PacketReader::feed(const std::uint8_t* data, std::size_t n) noexcept {
  for (std::size_t i = 0; i < n; ++i) {
    if (len_ == buf_.size()) {  // never more than a few packets: drop the oldest half
      std::memmove(buf_.data(), buf_.data() + buf_.size() / 2, buf_.size() / 2);
      len_ = buf_.size() / 2;
      dropped_ += static_cast<std::uint32_t>(buf_.size() / 2);
    }
    buf_[len_++] = data[i];
  }
}

bool PacketReader::next(Packet& out) noexcept {
  std::size_t at = 0;
  while (true) {
    while (at < len_ && buf_[at] != '<') ++at, ++dropped_;  // resynchronise on '<'
    if (len_ - at < 16) break;
    if (buf_[at + 15] == '>') {
      std::memcpy(out.data(), buf_.data() + at, 16);
      std::memmove(buf_.data(), buf_.data() + at + 16, len_ - at - 16);
      len_ -= at + 16;
      return true;
    }
    ++at, ++dropped_;  // a '<' that does not start a packet
  }
  std::memmove(buf_.data(), buf_.data() + at, len_ - at);
  len_ -= at;
  return false;
}

}  // namespace pcnl::falcon
