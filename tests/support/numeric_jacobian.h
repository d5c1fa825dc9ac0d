#pragma once
// Central differences for checking analytic derivatives: column j of d f / d x is
// (f(x + h e_j) - f(x - h e_j)) / (2 h), truncation O(h^2 f'''), rounding O(eps |f| / h).

#include <type_traits>

#include <Eigen/Core>

namespace omniloc::test {

// f maps an Eigen vector (the type of x) to an Eigen vector or a scalar (a 1 x n row).
template <typename F, typename Vec>
Eigen::MatrixXd numericJacobian(F&& f, const Vec& x, double h) {
  auto eval = [&](const Vec& at) -> Eigen::VectorXd {
    const auto y = f(at);
    if constexpr (std::is_arithmetic_v<std::decay_t<decltype(y)>>) return Eigen::VectorXd::Constant(1, y);
    else return y;
  };
  Eigen::MatrixXd J;
  for (Eigen::Index j = 0; j < x.size(); ++j) {
    Vec xp = x, xm = x;
    xp(j) += h;
    xm(j) -= h;
    const Eigen::VectorXd d = (eval(xp) - eval(xm)) / (2 * h);
    if (j == 0) J.resize(d.size(), x.size());
    J.col(j) = d;
  }
  return J;
}

// d f / d t of a function of one scalar (an Eigen vector result).
template <typename F>
Eigen::VectorXd numericDerivative(F&& f, double t, double h) {
  return numericJacobian([&](const Eigen::Matrix<double, 1, 1>& s) -> Eigen::VectorXd { return f(s(0)); },
                         Eigen::Matrix<double, 1, 1>(t), h);
}

}  // namespace omniloc::test
