// A small valid prepared object (docs/DATASET_FORMAT.md) for the dataset fuzz target and its
// seed corpus: its files' names and bytes, written with rayonet's own writers.
#pragma once

#include <array>
#include <string>

namespace rayonet::fuzz {

// The files of an object that the loader reads (core/data/dataset.cpp), in the order the
// dataset target's first byte chooses them.
constexpr std::array<const char*, 5> kObjectFiles = {"meta.json", "cameras.safetensors", "rays.safetensors",
                                                     "points.safetensors", "surface.safetensors"};

// Writes the valid object into `dir` (which must exist): 2 views of 3 rays with 10 samples,
// 9 evaluation points, 4 surface points.
void write_valid_object(const std::string& dir);

}  // namespace rayonet::fuzz
