#pragma once
// A CSV table whose columns are declared once: the header comes from the column list, and a row
// of another width is a logic error (caught by every test that writes the file), so a column
// added to the header without its value, or the other way round, cannot ship. Values are
// written with operator<< at the table's precision; a comment line ("# ...") may precede the
// header.
#include <cstddef>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace periscale::workflows {

class CsvTable {
public:
  // precision < 0: the stream's default (6 significant digits)
  CsvTable(const std::string& comment, std::vector<std::string> columns, int precision = -1)
      : columns_(std::move(columns)) {
    if (!comment.empty()) out_ << "# " << comment << "\n";
    for (std::size_t c = 0; c < columns_.size(); ++c) out_ << (c ? "," : "") << columns_[c];
    out_ << "\n";
    if (precision >= 0) out_ << std::setprecision(precision);
  }
  template <class... V> void row(const V&... values) {
    if (sizeof...(V) != columns_.size()) width_error(sizeof...(V));
    std::size_t c = 0;
    ((out_ << (c++ ? "," : "") << values), ...);
    out_ << "\n";
  }
  // a row of one type from a container (e.g. the columns of a sample)
  template <class Range> void row_of(const Range& values) {
    std::size_t c = 0;
    for (const auto& v : values) out_ << (c++ ? "," : "") << v;
    if (c != columns_.size()) width_error(c);
    out_ << "\n";
  }
  // the pieces of one row written in turn: cell(...) for each value, then end_row()
  template <class V> CsvTable& cell(const V& v) {
    out_ << (cells_++ ? "," : "") << v;
    return *this;
  }
  void end_row() {
    if (cells_ != columns_.size()) width_error(cells_);
    cells_ = 0;
    out_ << "\n";
  }
  std::string text() const { return out_.str(); }
  std::size_t width() const { return columns_.size(); }

private:
  [[noreturn]] void width_error(std::size_t n) const {
    throw std::logic_error("CsvTable: a row of " + std::to_string(n) + " values for " +
                           std::to_string(columns_.size()) + " columns (" + columns_.front() +
                           ", ...)");
  }
  std::vector<std::string> columns_;
  std::ostringstream out_;
  std::size_t cells_ = 0;
};

} // namespace periscale::workflows
