#pragma once
// The text and colour calls every Cairo drawing in Keylight goes through: one typeface
// (DejaVu Sans, Debian's fonts-dejavu-core), colours from palette.h.

#include <keylight/plot/palette.h>

#include <cairo.h>

#include <string>

namespace keylight {

inline constexpr const char* kFontFamily = "DejaVu Sans";

void setColour(cairo_t* cr, const Colour& colour, double alpha = 1.0);
// The typeface at `size` (user units), regular or bold.
void selectFont(cairo_t* cr, double size, bool bold = false);
// The advance width of `text` in the current font.
double textAdvance(cairo_t* cr, const std::string& text);

}  // namespace keylight
