#include "store/database.hpp"

#include "store/postgres.hpp"
#include "store/sqlite.hpp"

#include <sqlite3.h>

#include <bit>

namespace grainflow::store {

Error::Error(int code, const std::string& message) : std::runtime_error(message), code_(code) {}

bool Error::transient() const noexcept {
  switch (code_ & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_FULL:
    case SQLITE_IOERR:
    case SQLITE_READONLY:
    case SQLITE_CANTOPEN: return true;
    default: return false;
  }
}

Bytes encode_doubles(std::span<const double> values) {
  // Byte by byte rather than memcpy so the stored bytes are the same on any host byte order.
  Bytes bytes(values.size() * 8);
  for (std::size_t i = 0; i < values.size(); ++i) {
    auto bits = std::bit_cast<std::uint64_t>(values[i]);
    for (std::size_t b = 0; b < 8; ++b) bytes[i * 8 + b] = static_cast<std::byte>(bits >> (8 * b));
  }
  return bytes;
}

std::vector<double> decode_doubles(std::span<const std::byte> bytes) {
  if (bytes.size() % 8 != 0) {
    throw Error(SQLITE_MISMATCH, "BLOB of " + std::to_string(bytes.size()) + " bytes is not an array of doubles");
  }
  std::vector<double> values(bytes.size() / 8);
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::uint64_t bits = 0;
    for (std::size_t b = 0; b < 8; ++b) bits |= static_cast<std::uint64_t>(bytes[i * 8 + b]) << (8 * b);
    values[i] = std::bit_cast<double>(bits);
  }
  return values;
}

const Value& Row::at(int column) const {
  if (column < 0 || static_cast<std::size_t>(column) >= cells_.size()) {
    throw Error(SQLITE_RANGE, "no column " + std::to_string(column) + " in a row of " + std::to_string(cells_.size()));
  }
  return cells_[static_cast<std::size_t>(column)];
}

bool Row::is_null(int column) const { return std::holds_alternative<std::nullptr_t>(at(column)); }

std::int64_t Row::column_int64(int column) const {
  const Value& v = at(column);
  if (const auto* i = std::get_if<std::int64_t>(&v)) return *i;
  if (const auto* d = std::get_if<double>(&v)) return static_cast<std::int64_t>(*d);
  if (is_null(column)) return 0;
  throw Error(SQLITE_MISMATCH, "column " + std::to_string(column) + " is not a number");
}

double Row::column_double(int column) const {
  const Value& v = at(column);
  if (const auto* d = std::get_if<double>(&v)) return *d;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return static_cast<double>(*i);
  if (is_null(column)) return 0;
  throw Error(SQLITE_MISMATCH, "column " + std::to_string(column) + " is not a number");
}

std::string Row::column_text(int column) const {
  const Value& v = at(column);
  if (const auto* s = std::get_if<std::string>(&v)) return *s;
  if (const auto* i = std::get_if<std::int64_t>(&v)) return std::to_string(*i);
  if (is_null(column)) return {};
  throw Error(SQLITE_MISMATCH, "column " + std::to_string(column) + " is not text");
}

std::span<const std::byte> Row::column_blob(int column) const {
  const Value& v = at(column);
  if (const auto* b = std::get_if<Bytes>(&v)) return *b;
  if (is_null(column)) return {};
  throw Error(SQLITE_MISMATCH, "column " + std::to_string(column) + " is not a BLOB");
}

std::vector<double> Row::column_doubles(int column) const { return decode_doubles(column_blob(column)); }

std::optional<std::int64_t> Row::column_optional_int64(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_int64(column);
}

std::optional<std::string> Row::column_optional_text(int column) const {
  if (is_null(column)) return std::nullopt;
  return column_text(column);
}

bool is_postgres_uri(std::string_view db) { return db.starts_with("postgresql://") || db.starts_with("postgres://"); }

std::unique_ptr<Database> open_database(const std::string& db) {
  if (is_postgres_uri(db)) return std::make_unique<PgDatabase>(db);
  return std::make_unique<SqliteDatabase>(db);
}

}  // namespace grainflow::store
