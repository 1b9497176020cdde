#include <gtest/gtest.h>
TEST(Csv, Placeholder) {}
