#pragma once
// A run of a tool's plain options as one table of (flag, variable, help) rows instead of one
// registration each.
//
// \code
//   lapfov::app::add_option_rows(app, {{"--name", &o.name, "sequence name in the file"},
//                                      {"--frames", &o.frames, "stops on the path"}});
// \endcode
#include <cstdint>
#include <initializer_list>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include <CLI/CLI.hpp>

namespace lapfov::app {

/// One plain option: its flag (with any alias, "--input-height,--height"), the variable it sets
/// (its value is the default --help shows; a bool makes a flag) and its help line.
struct OptionRow {
  const char* name;
  std::variant<bool*, int*, long*, unsigned*, std::uint64_t*, double*, std::string*,
               std::vector<double>*, std::vector<std::string>*>
      target;
  const char* help;
};

/// Registers `rows` on `app` in their order, each as `app.add_option(name, *target, help)` (a
/// bool as `add_flag`). An option with a check, a count or a callback stays a call of its own.
inline void add_option_rows(CLI::App& app, std::initializer_list<OptionRow> rows) {
  for (const OptionRow& r : rows)
    std::visit(
        [&](auto* target) {
          if constexpr (std::is_same_v<decltype(target), bool*>)
            app.add_flag(r.name, *target, r.help);
          else
            app.add_option(r.name, *target, r.help);
        },
        r.target);
}

}  // namespace lapfov::app
