// Small text helpers shared by every writer and error message: number
// formatting, joining, CSV quoting, elapsed time. One copy each, here.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace cpsim {

// `v` as std::ostream writes it with `significant_digits` significant digits
// (6: the stream default, "0.1", "1e-05"; 9: every float; 17: every double).
std::string FormatNumber(double v, int significant_digits = 6);
// The shortest text that reads back to the same double (std::to_chars: "0.03",
// "1e-05", "0.30000000000000004").
std::string FormatShortest(double v);
// Fixed-point text of an optional value with `digits` decimals ("n/a" when
// undefined or not finite).
std::string FormatFixed(const std::optional<double>& v, int digits = 4);
// items[0] + sep + items[1] + ... ("" for none).
std::string Join(const std::vector<std::string>& items, const std::string& sep);
// A CSV field (RFC 4180): `s` itself, or in double quotes with inner quotes
// doubled when it holds a comma, a double quote, CR or LF.
std::string CsvField(const std::string& s);
// Wall-clock seconds since `t0` (steady clock).
double SecondsSince(std::chrono::steady_clock::time_point t0);

}  // namespace cpsim
