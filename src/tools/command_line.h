#pragma once
// The command line of every tool in src/tools: one parse, the same --help and the same usage errors.
#include <boost/program_options.hpp>

#include <iostream>
#include <optional>

namespace leaf_probe::tools {

/// Exit status of a tool given a bad command line.
constexpr int kExitUsage = 2;

/// Parses argv into the variables `shown` (and `hidden`, for positional arguments not listed in the help) name.
/// Returns the status to exit with when the tool should stop: 0 after printing the help on stdout (before required
/// options are checked, so `--help` alone works), kExitUsage after naming what is wrong, with the usage, on stderr.
/// Returns nothing when the tool should go on.
inline std::optional<int> parseCommandLine(
    int argc, char** argv, const char* name, const boost::program_options::options_description& shown,
    boost::program_options::variables_map& vm, const boost::program_options::options_description* hidden = nullptr,
    const boost::program_options::positional_options_description* positional = nullptr) {
  namespace po = boost::program_options;
  po::options_description all;
  all.add(shown);
  if (hidden) all.add(*hidden);
  try {
    po::command_line_parser parser(argc, argv);
    parser.options(all);
    if (positional) parser.positional(*positional);
    po::store(parser.run(), vm);
    if (vm.count("help")) {
      std::cout << shown << "\n";
      return 0;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    std::cerr << name << ": " << e.what() << "\n" << shown << "\n";
    return kExitUsage;
  }
  return std::nullopt;
}

}  // namespace leaf_probe::tools
