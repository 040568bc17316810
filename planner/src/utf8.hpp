// UTF-8 checks shared by the planner's readers of untrusted text (task files,
// session events). Internal to planner/.
#pragma once

#include <cstddef>

namespace vap::planner::detail {

// Length of the well-formed UTF-8 sequence (RFC 3629: shortest form, no
// surrogates, at most U+10FFFF) that starts at bytes[i] with a byte >= 0x80,
// or 0 when it is not one. i < size.
inline std::size_t utf8_sequence_length(const unsigned char* bytes, std::size_t i, std::size_t size) {
  const unsigned char c = bytes[i];
  std::size_t length = 0;
  unsigned code = 0, least = 0;
  if (c >= 0xC2 && c <= 0xDF) {
    length = 2, code = c & 0x1Fu, least = 0x80;
  } else if (c >= 0xE0 && c <= 0xEF) {
    length = 3, code = c & 0x0Fu, least = 0x800;
  } else if (c >= 0xF0 && c <= 0xF4) {
    length = 4, code = c & 0x07u, least = 0x10000;
  }
  bool valid = length > 0 && i + length <= size;
  for (std::size_t k = 1; valid && k < length; ++k) {
    valid = (bytes[i + k] & 0xC0u) == 0x80u;
    code = (code << 6) | (bytes[i + k] & 0x3Fu);
  }
  valid = valid && code >= least && code <= 0x10FFFF && !(code >= 0xD800 && code <= 0xDFFF);
  return valid ? length : 0;
}

}  // namespace vap::planner::detail
