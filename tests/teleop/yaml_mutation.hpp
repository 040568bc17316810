// Seeded mutations of a YAML text for the parsers' randomized tests (the fuzz
// targets of the mapping and teleop configuration files): truncation,
// deletion, YAML-special and arbitrary bytes, duplicated slices, deep nesting,
// anchors and aliases, garbage, and optionally changed digits.
#pragma once

#include <cstddef>
#include <random>
#include <string>

namespace vap::teleop::test_support {

inline std::string mutate_yaml(std::string text, std::mt19937& rng, bool change_digits) {
  static const std::string specials = ":-?[]{},&*!|>'\"%@`#\n\t \\0123456789.~";
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const int mutations = 1 + static_cast<int>(pick(4));
  for (int k = 0; k < mutations; ++k) {
    const std::size_t at = text.empty() ? 0 : pick(text.size());
    switch (pick(change_digits ? 9 : 8)) {
      case 0:
        text = text.substr(0, at);
        break;  // truncate
      case 1:
        text.erase(at, 1 + pick(20));
        break;  // delete a run
      case 2:
        text.insert(at, 1, specials[pick(specials.size())]);
        break;  // insert a YAML-ish byte
      case 3:
        if (!text.empty()) text[at] = static_cast<char>(pick(256));
        break;  // any byte
      case 4:
        text.insert(at, text.substr(pick(text.size() + 1), pick(40)));
        break;  // duplicate a slice
      case 5:
        text.insert(at, std::string(1 + pick(300), "[{&*"[pick(4)]));
        break;  // nesting, anchors
      case 6:
        text.insert(at, "&a [*a, *a]\n");
        break;
      case 7:
        if (change_digits) {  // a digit changed: mostly still a number, sometimes out of range
          const std::size_t digit = text.find_first_of("0123456789", at);
          if (digit != std::string::npos) text[digit] = "0123456789-"[pick(11)];
          break;
        }
        [[fallthrough]];
      default: {  // garbage
        std::string junk(pick(64), '\0');
        for (char& c : junk) c = static_cast<char>(pick(256));
        text.insert(at, junk);
      }
    }
  }
  return text;
}

}  // namespace vap::teleop::test_support
