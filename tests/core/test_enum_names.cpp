// The enum name tables: names by value, parsing back, the one-line error listing the choices.
#include <gtest/gtest.h>

#include "lapfov/core/enum_names.hpp"

namespace {
enum class Colour { kRed, kGreen, kBlue };
constexpr const char* kColourNames[] = {"red", "green", "blue"};
}  // namespace

TEST(EnumNames, NamesParseBackAndRefuseWithTheChoices) {
  using lapfov::core::enum_name;
  using lapfov::core::enum_parse;
  EXPECT_STREQ(enum_name(Colour::kGreen, kColourNames), "green");
  EXPECT_STREQ(enum_name(static_cast<Colour>(7), kColourNames), "?");
  for (Colour c : {Colour::kRed, Colour::kGreen, Colour::kBlue})
    EXPECT_EQ(enum_parse<Colour>(enum_name(c, kColourNames), kColourNames, "--colour"), c);
  try {
    enum_parse<Colour>("Red", kColourNames, "--colour");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "--colour must be red|green|blue, got 'Red'");
  }
}
