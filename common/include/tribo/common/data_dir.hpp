#pragma once
// Where tribo's shared files are (the QoS profiles and the scenario configurations of config/). Setup only.
//   1. $TRIBO_DATA_DIR, when set;
//   2. <directory of the executable>/../share/tribo, when it holds qos.xml: an installed package (/usr/bin ->
//      /usr/share/tribo) or one extracted anywhere (dpkg-deb -x);
//   3. the source tree's config/, only for an executable inside the build tree it was built in.
// Never the working directory: a program started elsewhere does not pick up whatever config/ lies there.
#include <filesystem>
#include <optional>
#include <string>

namespace tribo {

// Throws std::runtime_error saying where it looked when none of the three holds qos.xml.
std::filesystem::path data_dir();
// The checkout this executable was built from, when it runs inside that build tree (for its scripts/).
std::optional<std::filesystem::path> source_tree();
// data_dir() / name; throws with the path and what to fix when the file is not there.
std::filesystem::path data_file(const std::string& name);

}  // namespace tribo
