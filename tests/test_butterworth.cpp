#include "testing.hpp"

#include <cmath>
#include <complex>
#include <numbers>

namespace ilc {
namespace {

struct Reference {
  int order;
  double cutoff;
  std::vector<double> b, a;
};

// scipy.signal.butter(order, cutoff), scipy 1.10.1, printed with repr().
const std::vector<Reference> kScipy = {
    {1, 0.2, {0.2452372752527856, 0.2452372752527856}, {1.0, -0.5095254494944288}},
    {2, 0.2, {0.06745527388907192, 0.13491054777814385, 0.06745527388907192},
     {1.0, -1.1429805025399011, 0.41280159809618877}},
    {2, 0.05, {0.005542717210280681, 0.011085434420561362, 0.005542717210280681},
     {1.0, -1.7786317778245846, 0.8008026466657073}},
    {3, 0.5, {0.16666666666666666, 0.5, 0.5, 0.16666666666666666},
     {1.0, 5.551115123125783e-17, 0.3333333333333333, 0.0}},
    {4, 0.1,
     {0.00041659920440659937, 0.0016663968176263975, 0.002499595226439596,
      0.0016663968176263975, 0.00041659920440659937},
     {1.0, -3.180638548874719, 3.8611943489942133, -2.1121553551109686, 0.43826514226197977}},
    {5, 0.33,
     {0.010191759341989359, 0.050958796709946796, 0.10191759341989359, 0.10191759341989359,
      0.050958796709946796, 0.010191759341989359},
     {1.0, -1.6779112048490508, 1.625619776146699, -0.8315374360729499, 0.23835702434306802,
      -0.028391860624106903}},
    {6, 0.7,
     {0.14773249954947346, 0.8863949972968408, 2.215987493242102, 2.954649990989469,
      2.215987493242102, 0.8863949972968408, 0.14773249954947346},
     {1.0, 2.3797210445547736, 2.9104065678646847, 2.0551314367730953, 0.8779238976340875,
      0.2098654503596893, 0.021831573979971805}},
    {8, 0.25,
     {0.00010791128473110382, 0.0008632902778488306, 0.003021515972470907, 0.006043031944941814,
      0.007553789931177268, 0.006043031944941814, 0.003021515972470907, 0.0008632902778488306,
      0.00010791128473110382},
     {1.0, -3.983784273174194, 7.536234110120898, -8.599815064801398, 6.400154060347637,
      -3.1560252607305648, 1.0016965795512833, -0.1863424776774852, 0.015507615254986878}},
    {8, 0.9,
     {0.44508427467139355, 3.5606741973711484, 12.462359690799019, 24.924719381598038,
      31.155899226997548, 24.924719381598038, 12.462359690799019, 3.5606741973711484,
      0.44508427467139355},
     {1.0, 6.390364563108543, 18.000338335739908, 29.171099374882864, 29.731375438327472,
      19.505631768126655, 8.040995932998943, 1.903668891132587, 0.19810001155979165}},
};

void expect_coefficients(const std::vector<double>& actual, const std::vector<double>& expected) {
  // The design trims exact trailing zeros, so compare against the reference padded with zeros.
  ASSERT_LE(actual.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const double v = i < actual.size() ? actual[i] : 0.0;
    EXPECT_NEAR(v, expected[i], 1e-12 * std::max(1.0, std::abs(expected[i]))) << "coefficient " << i;
  }
}

TEST(Butterworth, EqualsScipyReferenceDesign) {
  for (const Reference& r : kScipy) {
    SCOPED_TRACE("order " + std::to_string(r.order) + " cutoff " + std::to_string(r.cutoff));
    const TransferFunction h = butterworth(r.order, r.cutoff);
    expect_coefficients(h.num(), r.b);
    expect_coefficients(h.den(), r.a);
  }
}

TEST(Butterworth, UnitStaticGainAndHalfPowerAtTheCutoff) {
  for (int order = 1; order <= 8; ++order) {
    for (double c : {0.05, 0.2, 0.5, 0.8}) {
      const TransferFunction h = butterworth(order, c);
      // Polynomial coefficients of high-order low-cutoff filters are ill-conditioned (all poles
      // cluster near q = 1): orders 6-8 at 0.05 lose 10 digits or more 
      // (scipy's order 8 at 0.05 has dc gain 1 - 2.5e-8).
      const double tol = order >= 6 && c < 0.1 ? 1e-7 : 1e-11;
      EXPECT_NEAR(h.dc_gain(), 1.0, tol);
      // |H(e^{i w})| at w = pi c.
      const std::complex<double> q_inv = std::polar(1.0, -std::numbers::pi * c);
      std::complex<double> b(0.0), a(0.0), p(1.0);
      for (std::size_t i = 0; i < std::max(h.num().size(), h.den().size()); ++i, p *= q_inv) {
        if (i < h.num().size()) b += h.num()[i] * p;
        if (i < h.den().size()) a += h.den()[i] * p;
      }
      EXPECT_NEAR(std::abs(b / a), 1.0 / std::sqrt(2.0), 10 * tol) << order << " " << c;
    }
  }
}

TEST(Butterworth, RejectsOrderAndCutoffOutOfRange) {
  EXPECT_THROW(butterworth(0, 0.2), InvalidArgument);
  EXPECT_THROW(butterworth(9, 0.2), InvalidArgument);
  for (double c : {0.0, 1.0, 1.3, -0.1, double(NAN)}) EXPECT_THROW(butterworth(2, c), InvalidArgument) << c;
  try {
    butterworth(2, 1.3);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_STREQ(e.what(), "Butterworth cutoff 1.3 must be in (0, 1) as a fraction of Nyquist");
  }
}

}  // namespace
}  // namespace ilc
