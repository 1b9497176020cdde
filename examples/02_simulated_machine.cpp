// Example 2: a stand-in for a real machine, for trying the `ilc` tool between "trials".
//
// Reads the correction u (a CSV file as `ilc` writes it: a header naming the axes, then n rows)
// and writes what a machine would log: y = z + noise with z = G0 (u + r) - r, where G0 is the
// closed loop of example 1 (the paper's model (19) with an unmodelled resonance) and r the
// reference of examples/tool/ref.csv. One column per axis; each axis is the same machine.
//
// Run: example_02_simulated_machine u.csv y.csv [--seed S]
//      example_02_simulated_machine --write-reference ref.csv [--samples N]
#include "example_plant.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using namespace ilc;

using example::reference;
using example::true_plant;

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() >= 2 && args[0] == "--write-reference") {
    const Eigen::Index n = args.size() >= 4 && args[2] == "--samples" ? std::stol(args[3]) : 500;
    std::ofstream out(args[1]);
    const Vector r = reference(n);
    out << "joint1,joint2\n";
    out.precision(17);
    for (Eigen::Index t = 0; t < n; ++t) out << r[t] << "," << r[t] << "\n";
    return 0;
  }
  if (args.size() != 2 && args.size() != 4) {
    std::cerr << "usage: example_02_simulated_machine u.csv y.csv [--seed S]\n"
                 "       example_02_simulated_machine --write-reference ref.csv [--samples N]\n";
    return 2;
  }
  const unsigned long seed = args.size() == 4 ? std::stoul(args[3]) : 1;
  std::ifstream in(args[0]);
  std::string header, line;
  std::getline(in, header);
  std::vector<std::vector<double>> columns;
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::string cell;
    for (std::size_t c = 0; std::getline(row, cell, ','); ++c) {
      if (columns.size() <= c) columns.emplace_back();
      columns[c].push_back(std::stod(cell));
    }
  }
  if (columns.empty()) {
    std::cerr << args[0] << ": no data\n";
    return 2;
  }
  const Eigen::Index n = static_cast<Eigen::Index>(columns[0].size());
  const Vector r = reference(n);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, std::sqrt(ilc::paper::r_n));  // Section V-C
  std::vector<Vector> y;
  for (const auto& c : columns) {
    const Vector u = Eigen::Map<const Vector>(c.data(), n);
    Vector yk = true_plant().filter(u + r) - r;  // z = G0 (u + r) - r, Fig. 3
    for (Eigen::Index t = 0; t < n; ++t) yk[t] += noise(rng) + r[t];  // the logged output y = z + r + noise
    y.push_back(yk);
  }
  std::ofstream out(args[1]);
  out << header << "\n";
  out.precision(17);
  for (Eigen::Index t = 0; t < n; ++t) {
    for (std::size_t c = 0; c < y.size(); ++c) out << (c ? "," : "") << y[c][t];
    out << "\n";
  }
  return 0;
}
