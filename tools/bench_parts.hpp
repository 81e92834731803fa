#pragma once
// What the bench's files share (bench.cpp, bench_sweeps.cpp): one `tribo up` run and the helpers of the tables.
#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string>

#include "tools/bench.hpp"

namespace tribo::bench {

// `tribo up` for o.duration_s into dir (with DDS-Security from secure_dir if given); its summary.json.
// machines > 1: `tribo up --machines N`, each machine's summary in dir/machine-M; the summary returned is null.
nlohmann::json run_tribo(const LatencyBenchOptions& o, const std::filesystem::path& dir,
                         const std::string& secure_dir = "", int machines = 1);
// j[path...] or null where any step is missing (a const json's operator[] must not be given a missing key).
nlohmann::json get(const nlohmann::json& j, std::initializer_list<const char*> path);
// A number to one decimal ("–" if it is not one); KiB as MiB.
std::string cell(const nlohmann::json& v);
std::string mib(const nlohmann::json& kib);

}  // namespace tribo::bench
