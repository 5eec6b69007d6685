// The network: forward pass by hand, backpropagation against finite
// differences, and the per-layer learning rate of §4.4.3.
#include "wirefit/common/network.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace wirefit {
namespace {

double loss(const Network& net, const std::vector<double>& x, const std::vector<double>& t) {
  NetworkWorkspace ws(net.shape());
  net.forward(x.data(), ws);
  double e = 0.0;
  for (std::size_t k = 0; k < t.size(); ++k) e += 0.5 * (ws.outputs[k] - t[k]) * (ws.outputs[k] - t[k]);
  return e;
}

// A 2-2-1 network evaluated by hand with the documented parameter layout.
TEST(Network, ForwardMatchesHandComputation) {
  Network net({2, 2, 1}, /*fast_tanh=*/false);
  // W1 column-major (h x i): [[0.1, 0.3], [0.2, 0.4]]; b1 = [0.5, -0.5];
  // W2 (1 x 2) = [0.7, -0.8]; b2 = [0.05].
  const std::vector<double> p = {0.1, 0.2, 0.3, 0.4, 0.5, -0.5, 0.7, -0.8, 0.05};
  std::copy(p.begin(), p.end(), net.parameters().begin());
  const std::vector<double> x = {1.0, -2.0};
  NetworkWorkspace ws(net.shape());
  net.forward(x.data(), ws);
  const double h0 = std::tanh(0.1 * 1.0 + 0.3 * -2.0 + 0.5);
  const double h1 = std::tanh(0.2 * 1.0 + 0.4 * -2.0 - 0.5);
  EXPECT_DOUBLE_EQ(ws.hidden[0], h0);
  EXPECT_DOUBLE_EQ(ws.hidden[1], h1);
  EXPECT_DOUBLE_EQ(ws.outputs[0], std::tanh(0.7 * h0 - 0.8 * h1 + 0.05));
}

// Input scaling (SignalScaling): the network sees (x - offset) * scale, by
// hand; its gradient still matches central differences; copy_from carries it.
TEST(Network, InputScalingIsAppliedBeforeTheFirstLayer) {
  Network net({2, 2, 1}, false);
  const std::vector<double> p = {0.1, 0.2, 0.3, 0.4, 0.5, -0.5, 0.7, -0.8, 0.05};
  std::copy(p.begin(), p.end(), net.parameters().begin());
  const std::vector<double> offset = {2.0, -1.0}, scale = {0.5, 4.0};
  net.set_input_scaling(offset, scale);
  const std::vector<double> x = {4.0, -1.5};  // enters as (1.0, -2.0)
  NetworkWorkspace ws(net.shape());
  net.forward(x.data(), ws);
  EXPECT_DOUBLE_EQ(ws.input[0], 1.0);
  EXPECT_DOUBLE_EQ(ws.input[1], -2.0);
  const double h0 = std::tanh(0.1 * 1.0 + 0.3 * -2.0 + 0.5), h1 = std::tanh(0.2 * 1.0 + 0.4 * -2.0 - 0.5);
  EXPECT_DOUBLE_EQ(ws.outputs[0], std::tanh(0.7 * h0 - 0.8 * h1 + 0.05));

  const std::vector<double> t = {0.3};
  std::vector<double> grad(net.parameters().size());
  net.gradient(t.data(), ws, grad);
  for (std::size_t k = 0; k < grad.size(); ++k) {
    const double orig = net.parameters()[k], h = 1e-6;
    net.parameters()[k] = orig + h;
    const double plus = loss(net, x, t);
    net.parameters()[k] = orig - h;
    const double minus = loss(net, x, t);
    net.parameters()[k] = orig;
    EXPECT_NEAR(grad[k], (plus - minus) / (2 * h), 1e-8) << k;
  }
  Network copy({2, 2, 1}, false);
  copy.copy_from(net);
  EXPECT_EQ(std::vector<double>(copy.input_scale().begin(), copy.input_scale().end()), scale);
  EXPECT_EQ(std::vector<double>(copy.input_offset().begin(), copy.input_offset().end()), offset);
  copy.reset_input_scaling();
  EXPECT_EQ(copy.input_scale()[1], 1.0);
  EXPECT_EQ(copy.input_offset()[0], 0.0);
}

// Backpropagation's gradient equals central differences of the squared error.
TEST(Network, GradientMatchesFiniteDifferences) {
  for (bool fast : {false, true}) {
    Network net({7, 10, 27}, fast);
    Rng rng(42);
    net.randomize(rng, 1.5);
    std::vector<double> x(7), t(27);
    for (auto& v : x) v = rng.uniform(-1, 1);
    for (auto& v : t) v = rng.uniform(-0.9, 0.9);
    NetworkWorkspace ws(net.shape());
    net.forward(x.data(), ws);
    std::vector<double> grad(net.parameters().size());
    net.gradient(t.data(), ws, grad);
    const double h = 1e-6;
    for (std::size_t k = 0; k < grad.size(); ++k) {
      const double orig = net.parameters()[k];
      net.parameters()[k] = orig + h;
      const double plus = loss(net, x, t);
      net.parameters()[k] = orig - h;
      const double minus = loss(net, x, t);
      net.parameters()[k] = orig;
      const double numeric = (plus - minus) / (2 * h);
      EXPECT_NEAR(grad[k], numeric, 1e-7 + 1e-5 * std::fabs(numeric))
          << "parameter " << k << (fast ? " (fast tanh)" : "");
    }
  }
}

// One incremental step subtracts alpha/sqrt(inputs) times the gradient in the
// hidden layer and alpha/sqrt(hidden) times it in the output layer (§4.4.3).
TEST(Network, BackpropagationUsesPerLayerFanInRates) {
  const NetworkShape shape{4, 9, 3};
  Network net(shape, false);
  Rng rng(1);
  net.randomize(rng, 1.0);
  const std::vector<double> x = {0.3, -0.2, 0.9, -0.7}, t = {0.5, -0.5, 0.1};
  NetworkWorkspace ws(shape);
  net.forward(x.data(), ws);
  std::vector<double> grad(shape.parameter_count());
  net.gradient(t.data(), ws, grad);
  const std::vector<double> before(net.parameters().begin(), net.parameters().end());
  net.forward(x.data(), ws);
  net.backpropagate(t.data(), 0.25, ws);
  const std::size_t hidden_block = 4 * 9 + 9;
  for (std::size_t k = 0; k < before.size(); ++k) {
    const double rate = k < hidden_block ? 0.25 / 2.0 : 0.25 / 3.0;  // sqrt(4), sqrt(9)
    EXPECT_NEAR(net.parameters()[k], before[k] - rate * grad[k], 1e-15) << "parameter " << k;
  }
  EXPECT_LT(loss(net, x, t), [&] {
    Network copy(shape, false);
    std::copy(before.begin(), before.end(), copy.parameters().begin());
    return loss(copy, x, t);
  }());
}

// Initial weights are small, seeded, and bounded by scale/sqrt(fan-in).
TEST(Network, RandomizeIsSeededAndBounded) {
  Network a({16, 20, 45}), b({16, 20, 45});
  Rng ra(9), rb(9);
  a.randomize(ra, 0.5);
  b.randomize(rb, 0.5);
  EXPECT_TRUE(std::equal(a.parameters().begin(), a.parameters().end(), b.parameters().begin()));
  const std::size_t hidden_block = 16 * 20 + 20;
  for (std::size_t k = 0; k < a.parameters().size(); ++k) {
    const double bound = k < hidden_block ? 0.5 / 4.0 : 0.5 / std::sqrt(20.0);
    EXPECT_LE(std::fabs(a.parameters()[k]), bound);
  }
}

}  // namespace
}  // namespace wirefit
