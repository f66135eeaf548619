#pragma once
// One palette for every picture Keylight draws (the light-path plot, the objective
// landscapes, the render overlay, the benchmarks' charts), so that a light role or a
// landscape height has the same colour everywhere.

#include <keylight/render/lights.h>

#include <array>
#include <cstdint>

namespace keylight {

// A colour with components in [0, 1], as Cairo takes them.
struct Colour {
  double r, g, b;
};
constexpr Colour colour255(int r, int g, int b) { return {r / 255.0, g / 255.0, b / 255.0}; }

// The light roles, as the paper's Fig. 1 draws them: key red, fill green, detail blue.
inline constexpr Colour kKeyColour = colour255(220, 40, 40);
inline constexpr Colour kFillColour = colour255(40, 200, 60);
inline constexpr Colour kDetailColour = colour255(110, 190, 255);
Colour roleColour(LightRole role);

// Ink and paper.
inline constexpr Colour kInk = colour255(25, 25, 30);           // text and axes
inline constexpr Colour kMuted = colour255(95, 95, 105);        // secondary text
inline constexpr Colour kFrameLine = colour255(175, 175, 185);  // panel frames
inline constexpr Colour kGridLine = colour255(228, 228, 234);   // grid lines behind data
inline constexpr Colour kOutline = colour255(15, 15, 20);       // the dark rim under marks drawn over images
inline constexpr Colour kPaper = colour255(255, 255, 255);
inline constexpr Colour kMissing = colour255(128, 128, 128);  // NaN cells, forbidden nodes

// matplotlib's viridis at t in [0, 1] (clamped; NaN reads as 0): perceptually uniform,
// readable in grey scale and by colour-blind viewers, so that the eye reads landscape
// heights without a legend.
std::array<std::uint8_t, 3> viridis8(double t);
Colour viridis(double t);

// Colours for the series of a chart (matplotlib's "tab10" then three darker ones), by index
// modulo their count.
Colour seriesColour(int index);

}  // namespace keylight
