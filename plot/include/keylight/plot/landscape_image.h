#pragma once
// Picture of an objective slice over a light-direction grid ("landscape"), to check by
// eye that a term varies with the light direction and where its optimum lies: a reading
// of a term is of use only if it varies with the light on real data (docs/objectives.md,
// "Measured landscapes").

#include <keylight/planner/spherical_grid.h>
#include <keylight/plot/palette.h>  // viridis8

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

namespace keylight {

// Layout, in units of c = cell_pixels, on a black canvas of (lon_count + 5) c by
// (lat_count + 2) c pixels:
// - node (lon_index i, lat_index j) fills the c x c square at x = (1 + i) c, y = (1 + j) c:
//   longitude increases to the right (lon_min at the left) and latitude DOWNWARD, so
//   row 0 at the top is latitude lat_min = 0, the headlight pole, where key-light
//   optima often sit (section 5.3); a 1-cell black border surrounds the map;
// - a vertical colour bar of 2 x lat_count cells at x = (lon_count + 2) c, y = c, the
//   slice's maximum at its top row and its minimum at its bottom row.
// Values are normalised between the slice's finite minimum and maximum (a flat slice
// maps to the middle colour); NaN cells are grey (128, 128, 128). The node
// optimum_index gets a white cross with a 1-pixel black outline, centred on pixel
// (x + c/2, y + c/2) of its cell and clipped to the map; -1 draws no cross. No text.
// Written through writeImage8 (RGB, atomically). Throws std::invalid_argument for a slice of the wrong size, an
// optimum_index outside [-1, size), or cell_pixels outside [1, 64].
void writeLandscapePng(const std::filesystem::path& file, const SphericalGrid& grid, const std::vector<float>& slice,
                       int optimum_index, int cell_pixels = 4);

}  // namespace keylight
