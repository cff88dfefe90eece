#include "core/nmea/nmea.h"
#include <gtest/gtest.h>
TEST(X, Y) {}
