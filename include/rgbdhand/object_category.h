#pragma once

/// \file object_category.h
/// The categories of objects held in the hand or standing on a table (issue 9): the surveillance
/// thesis's six, shared by the synthetic scenes (synth_objects.h) and the object detector
/// (objects.h).

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace rgbdhand {

enum class ObjectCategory { kCup, kBox, kMug, kBook, kBottle, kBowl };
inline constexpr int kObjectCategoryCount = 6;

std::string ToString(ObjectCategory category);  ///< cup, box, mug, book, bottle, bowl
std::optional<ObjectCategory> ObjectCategoryFromString(std::string_view name);
/// The six, in enum order.
std::vector<ObjectCategory> AllObjectCategories();
/// "cup, box, mug, book, bottle, bowl" (for messages and --help).
std::string ObjectCategoryNames();
/// Parses a comma list of category names ("cup,mug"); empty text gives an empty list.
/// \throws InvalidArgument naming the first unknown name and the known ones.
std::vector<ObjectCategory> ParseObjectCategories(std::string_view comma_list);

}  // namespace rgbdhand
