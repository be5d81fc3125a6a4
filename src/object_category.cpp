#include "rgbdhand/object_category.h"

#include <array>

#include "rgbdhand/error.h"

namespace rgbdhand {

namespace {
constexpr std::array<std::string_view, kObjectCategoryCount> kNames = {"cup",  "box",    "mug",
                                                                       "book", "bottle", "bowl"};
}  // namespace

std::string ToString(ObjectCategory category) {
  const auto i = static_cast<size_t>(category);
  return i < kNames.size() ? std::string(kNames[i]) : std::string("unknown");
}

std::optional<ObjectCategory> ObjectCategoryFromString(std::string_view name) {
  for (size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<ObjectCategory>(i);
  return std::nullopt;
}

std::vector<ObjectCategory> AllObjectCategories() {
  std::vector<ObjectCategory> all;
  for (int i = 0; i < kObjectCategoryCount; ++i) all.push_back(static_cast<ObjectCategory>(i));
  return all;
}

std::string ObjectCategoryNames() {
  std::string out;
  for (std::string_view n : kNames) {
    if (!out.empty()) out += ", ";
    out += n;
  }
  return out;
}

std::vector<ObjectCategory> ParseObjectCategories(std::string_view comma_list) {
  std::vector<ObjectCategory> out;
  size_t start = 0;
  while (start <= comma_list.size() && !comma_list.empty()) {
    const size_t end = std::min(comma_list.find(',', start), comma_list.size());
    std::string_view item = comma_list.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    const auto c = ObjectCategoryFromString(item);
    if (!c) {
      throw InvalidArgument("unknown object category '" + std::string(item) +
                            "' (known: " + ObjectCategoryNames() + ")");
    }
    out.push_back(*c);
    start = end + 1;
  }
  return out;
}

}  // namespace rgbdhand
