// Small text-parsing helpers shared by the hand-written readers of key=value and line formats.
#pragma once

#include <string>

namespace igev {

// `s` without leading and trailing spaces, tabs, CR and LF.
std::string Trim(const std::string& s);
// Whole (trimmed) text as a finite double; false for empty text, trailing garbage, inf or nan.
bool ParseDouble(const std::string& text, double* value);
// Whole (trimmed) text as an integer-valued number with |v| <= 1e9 ("12", "12.0"; not "12.5").
bool ParseInt(const std::string& text, int* value);

}  // namespace igev
