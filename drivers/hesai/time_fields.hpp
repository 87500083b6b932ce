#pragma once
/// @file time_fields.hpp
/// PRIVATE: UTC calendar fields <-> seconds since 1970-01-01 (proleptic Gregorian, no leap
/// seconds), for the Hesai date/time tail fields.

#include <array>
#include <cstdint>

namespace liod::drivers::hesai::detail {

inline bool is_leap(int year) {
  return (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
}

inline int days_in_month(int year, int month) {
  constexpr std::array<int, 12> kDays = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  constexpr int kFebruary = 2;
  return kDays[static_cast<std::size_t>(month - 1)] + (month == kFebruary && is_leap(year) ? 1 : 0);
}

/// Leap years in [1, year].
inline std::int64_t leaps_through(std::int64_t year) {
  return year / 4 - year / 100 + year / 400;
}

/// Seconds since the epoch of a UTC date/time; false when a field is out of range.
inline bool utc_seconds(int year, int month, int day, int hour, int minute, int second,
                        std::int64_t& out) {
  constexpr int kEpochYear = 1970;
  constexpr int kMonths = 12, kHours = 24, kMinutes = 60, kSeconds = 60;
  if (year < kEpochYear || month < 1 || month > kMonths || day < 1 ||
      day > days_in_month(year, month) || hour < 0 || hour >= kHours || minute < 0 ||
      minute >= kMinutes || second < 0 || second >= kSeconds) {
    return false;
  }
  std::int64_t days =
      365LL * (year - kEpochYear) + leaps_through(year - 1) - leaps_through(kEpochYear - 1);
  for (int m = 1; m < month; ++m) days += days_in_month(year, m);
  days += day - 1;
  out = ((days * kHours + hour) * kMinutes + minute) * kSeconds + second;
  return true;
}

/// UTC fields of a time [s since epoch] in 1970..2169; false outside.
struct CivilTime {
  int year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
};
inline bool civil_from_seconds(std::int64_t seconds, CivilTime& out) {
  constexpr std::int64_t kSecondsPerDay = 86400;
  constexpr int kEpochYear = 1970, kLastYear = 2169;
  if (seconds < 0) return false;
  std::int64_t days = seconds / kSecondsPerDay;
  std::int64_t rest = seconds % kSecondsPerDay;
  int year = kEpochYear;
  while (year <= kLastYear && days >= (is_leap(year) ? 366 : 365)) {
    days -= is_leap(year) ? 366 : 365;
    ++year;
  }
  if (year > kLastYear) return false;
  int month = 1;
  while (days >= days_in_month(year, month)) {
    days -= days_in_month(year, month);
    ++month;
  }
  out.year = year;
  out.month = month;
  out.day = static_cast<int>(days) + 1;
  out.hour = static_cast<int>(rest / 3600);
  rest %= 3600;
  out.minute = static_cast<int>(rest / 60);
  out.second = static_cast<int>(rest % 60);
  return true;
}

}  // namespace liod::drivers::hesai::detail
