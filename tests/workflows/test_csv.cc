// CsvTable (workflows/common csv.h): the header comes from the declared columns, values keep the
// table's precision, and a row whose width differs from the header is refused.
#include "periscale/workflows/csv.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>

using periscale::workflows::CsvTable;

TEST(CsvTable, HeaderAndRowsFromTheDeclaredColumns) {
  CsvTable t("a comment", {"time_s", "speed_m_s", "flag"}, 4);
  t.row(1.23456789, 2., 1);
  t.cell(0.5).cell(NAN).cell("x").end_row();
  t.row_of(std::array<double, 3>{1., 2., 3.});
  EXPECT_EQ(t.text(), "# a comment\ntime_s,speed_m_s,flag\n1.235,2,1\n0.5,nan,x\n1,2,3\n");
}

TEST(CsvTable, RowOfAnotherWidthIsRefused) {
  CsvTable t("", {"a", "b"});
  EXPECT_THROW(t.row(1., 2., 3.), std::logic_error);
  EXPECT_THROW(t.row(1.), std::logic_error);
  EXPECT_THROW(t.row_of(std::array<double, 3>{1., 2., 3.}), std::logic_error);
  t.cell(1.);
  EXPECT_THROW(t.end_row(), std::logic_error);
  EXPECT_EQ(CsvTable("", {"a", "b"}).text(), "a,b\n"); // no comment line when none is given
}
