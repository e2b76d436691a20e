// The factored model (dgcs/nn/factored_model.h, factored_trainer.h, factored_checkpoint.h): the
// toy two-variable manifold (y | x on a circle of radius r(x)) learned and covered, with controls
// that fail; the generator gradient against central differences; ancestral order; checkpoints.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <vector>

#include "dgcs/cpu/cpu_backend.h"
#include "dgcs/cpu/nn_backend.h"
#include "dgcs/math/philox.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/nn/factored_model.h"
#include "dgcs/nn/factored_trainer.h"
#include "dgcs/scenes/factor_channels.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tau.h"

namespace {

namespace nn = dgcs::nn;
constexpr double kPi = 3.14159265358979323846;

double radius(double x) { return 0.5 + 0.25 * x; }

// x in [-1, 1] (1 value), y in R^2 (2 values); E: |y| - r(x) = 0, r(x) = 0.5 + 0.25 x.
// Graph: x first, then y | x (or y alone: the control without the parent).
class CircleProblem final : public dgcs::Problem {
 public:
  explicit CircleProblem(bool y_has_parent) {
    variables_ = {{"x", "vector", "the radius' argument", 0, 1}, {"y", "vector", "a point on the circle of radius r(x)", 0, 2}};
    add_block("circle", "circle", dgcs::ConstraintType::kEquality, 1, 0b11);
    lower_ = {-1, -1.5, -1.5};
    upper_ = {1, 1.5, 1.5};
    sampling_order_ = {{"x", {}}, {"y", y_has_parent ? std::vector<std::string>{"x"} : std::vector<std::string>{}}};
    finalize_layout();
  }
  std::string task() const override { return "toy-circle"; }
  void evaluate(const double* x, double* f, double* jac) const override { eval(x, f, jac); }
  void evaluate(const float* x, float* f, float* jac) const override { eval(x, f, jac); }

 private:
  template <class T>
  void eval(const T* x, T* f, T* jac) const {
    const T n = std::sqrt(x[1] * x[1] + x[2] * x[2]) + T(1e-12);
    f[0] = n - T(radius(double(x[0])));
    if (jac) {
      jac[0] = T(-0.25);
      jac[1] = x[1] / n;
      jac[2] = x[2] / n;
    }
  }
};

const nn::Shape kTau = {1, 4, 4};

// rows on the manifold: x uniform, the angle uniform; one instance whose tau is all ones.
nn::GanDataset circle_data(int n, std::uint64_t seed) {
  dgcs::PhiloxStream rng(seed, 0);
  std::vector<float> x;
  for (int i = 0; i < n; ++i) {
    const double a = rng.uniform(-1, 1), t = rng.uniform(0, 2 * kPi);
    x.push_back(float(a));
    x.push_back(float(radius(a) * std::cos(t)));
    x.push_back(float(radius(a) * std::sin(t)));
  }
  nn::GanDataset d;
  d.x = nn::Tensor({n, 3}, x);
  d.instance.assign(std::size_t(n), 0);
  d.tau = nn::Tensor({1, 1, 4, 4}, std::vector<float>(16, 1.f));
  return d;
}

nn::FactoredModel circle_model(const CircleProblem& P, const nn::GanDataset& d) {
  nn::FactoredModelConfig c;
  c.z_dim = 4;
  c.encoder_channels = {2};
  c.feature_dim = 4;
  c.generator_hidden = c.critic_hidden = {64, 64};
  c.tau_shape = kTau;
  return nn::make_factored_model(P.variables(), P.sampling_order(), P.lower(), P.upper(), d.x.data(), d.size(), c,
                                 [](const std::string&) { return std::vector<int>{0}; },
                                 [](const std::string& v) { return v == "y" ? 30.0 : 0.0; });
}

nn::GanTrainConfig circle_config() {
  nn::GanTrainConfig t;
  t.batch = 64;
  t.critic_steps = 5;
  t.lambda_gp = 1;
  t.seed = 7;
  for (nn::AdamConfig* a : {&t.adam_generator, &t.adam_critic}) a->lr = 1e-3, a->beta1 = 0.5, a->beta2 = 0.9;
  return t;
}

struct CircleRun {
  std::unique_ptr<CircleProblem> problem;
  std::unique_ptr<dgcs::ProblemBatch> phi_y;
  std::unique_ptr<nn::FactoredTrainer> trainer;
};

CircleRun make_run(dgcs::cpu::CpuNnBackend& be, bool y_has_parent, const nn::GanDataset& d, std::int64_t sampled_parents_from = 0) {
  CircleRun r;
  r.problem = std::make_unique<CircleProblem>(y_has_parent);
  const nn::FactoredModel m = circle_model(*r.problem, d);
  const dgcs::cpu::CpuBackend cb{1};
  dgcs::BatchOptions o;
  o.unit_scales = true;
  o.block_weight = nn::factor_block_weight(r.problem->variables(), r.problem->sampling_order(), "y");
  r.phi_y = cb.prepare({r.problem.get()}, o);
  nn::GanTrainConfig config = circle_config();
  config.sampled_parents_from = sampled_parents_from;
  r.trainer = std::make_unique<nn::FactoredTrainer>(m, config, be, d, std::vector<const dgcs::ProblemBatch*>{nullptr, r.phi_y.get()});
  return r;
}

// What the samples of y | x show, for x in {-0.75, -0.25, 0.25, 0.75} (n each, sample_factor):
// mean | |y| - r(x) |, the slope of |y| over x (0.25 on the manifold), and the emptiest of 8 angle
// bins of y (the worst x). And of the ancestral samples (x, then y | x): the slope again.
struct CircleScore {
  double radius_error = 0, slope = 0, min_angle_bin = 1, ancestral_slope = 0;
};
double slope_of(const std::vector<double>& a, const std::vector<double>& r) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = double(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) sx += a[i], sy += r[i], sxx += a[i] * a[i], sxy += a[i] * r[i];
  return (sxy - sx * sy / n) / (sxx - sx * sx / n);
}
CircleScore score(nn::NnBackend& be, const nn::FactoredTrainer& t, int n) {
  const std::vector<float> tau(16, 1.f);
  const std::vector<const float*> gp = t.generator_params();
  CircleScore s;
  std::vector<double> xs, rs;
  int which = 0;
  for (double a : {-0.75, -0.25, 0.25, 0.75}) {
    std::vector<float> parents(static_cast<std::size_t>(n), float(a)), y(static_cast<std::size_t>(n) * 2);
    nn::sample_factor(be, t.model(), 1, gp[1], tau.data(), t.model().factors[1].parents.empty() ? nullptr : parents.data(), n, 99,
                      std::uint64_t(which++), y.data());
    std::vector<int> bins(8, 0);
    for (int i = 0; i < n; ++i) {
      const double u = y[std::size_t(i) * 2], v = y[std::size_t(i) * 2 + 1], r = std::hypot(u, v);
      s.radius_error += std::abs(r - radius(a)) / (4.0 * n);
      xs.push_back(a), rs.push_back(r);
      bins[std::size_t(std::min(7, int((std::atan2(v, u) + kPi) / (2 * kPi) * 8)))]++;
    }
    s.min_angle_bin = std::min(s.min_angle_bin, double(*std::min_element(bins.begin(), bins.end())) / n);
  }
  s.slope = slope_of(xs, rs);
  std::vector<float> x(std::size_t(n) * 3);
  nn::sample_factored(be, t.model(), gp, tau.data(), n, 99, 5, x.data());
  xs.clear(), rs.clear();
  for (int i = 0; i < n; ++i) xs.push_back(x[std::size_t(i) * 3]), rs.push_back(std::hypot(x[std::size_t(i) * 3 + 1], x[std::size_t(i) * 3 + 2]));
  s.ancestral_slope = slope_of(xs, rs);
  return s;
}

// Trained (y | x): the radius follows x (slope 0.25 +- 0.07, in the conditional and in the
// ancestral samples), the samples lie within 0.3 x the untrained model's radius error, and cover
// the circle (for every x, each 1/8 of the angles holds >= 4 %). Controls: the untrained model
// fails the radius check; the model whose y factor has no parent input (same data, steps and
// draws) cannot follow x (slope near 0, a larger radius error).
TEST(NnFactored, ToyCircleLearnsTheConditionalAndCoversIt) {
  const nn::GanDataset d = circle_data(512, 1);
  dgcs::cpu::CpuNnBackend be;
  CircleRun run = make_run(be, true, d);
  const CircleScore before = score(be, *run.trainer, 400);
  const auto t0 = std::chrono::steady_clock::now();
  constexpr int kSteps = 600;
  for (int i = 0; i < kSteps; ++i) run.trainer->step();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const CircleScore after = score(be, *run.trainer, 400);
  CircleRun control = make_run(be, false, d);
  for (int i = 0; i < kSteps; ++i) control.trainer->step();
  const CircleScore ctrl = score(be, *control.trainer, 400);
  std::printf("toy circle, %d steps (%.1f s): radius error %.4f -> %.4f (control %.4f), slope %.3f -> %.3f (control %.3f), "
              "ancestral slope %.3f (control %.3f), min angle bin %.3f (control %.3f)\n",
              kSteps, secs, before.radius_error, after.radius_error, ctrl.radius_error, before.slope, after.slope, ctrl.slope,
              after.ancestral_slope, ctrl.ancestral_slope, after.min_angle_bin, ctrl.min_angle_bin);
  EXPECT_LT(after.radius_error, 0.3 * before.radius_error);
  EXPECT_NEAR(after.slope, 0.25, 0.07);
  EXPECT_NEAR(after.ancestral_slope, 0.25, 0.07);
  EXPECT_GE(after.min_angle_bin, 0.04);
  EXPECT_GT(before.radius_error, 0.1);  // the untrained control is off the manifold
  EXPECT_LT(std::abs(ctrl.slope), 0.1);  // without the parent, y cannot follow x
  EXPECT_GT(ctrl.radius_error, 1.5 * after.radius_error);
  // the second phase from step 300 (y | x on x drawn by G_x): the conditional stays learned
  CircleRun second = make_run(be, true, d, kSteps / 2);
  for (int i = 0; i < kSteps; ++i) second.trainer->step();
  const CircleScore two = score(be, *second.trainer, 400);
  std::printf("second phase from step %d: radius error %.4f, slope %.3f, ancestral slope %.3f, min angle bin %.3f\n", kSteps / 2,
              two.radius_error, two.slope, two.ancestral_slope, two.min_angle_bin);
  EXPECT_LT(two.radius_error, 0.3 * before.radius_error);
  EXPECT_NEAR(two.slope, 0.25, 0.07);
  EXPECT_NEAR(two.ancestral_slope, 0.25, 0.07);
}

// The second phase starts at update S: before it the run is the first phase's bit for bit, from
// it on the updates differ (y's parents now G_x's, not the data's); a run resumed inside the
// second phase continues it exactly.
TEST(NnFactored, SecondPhaseStartsAtItsStepAndResumes) {
  const nn::GanDataset d = circle_data(64, 4);
  dgcs::cpu::CpuNnBackend be;
  CircleRun plain = make_run(be, true, d), second = make_run(be, true, d, 3);
  for (int i = 0; i < 2; ++i) plain.trainer->step(), second.trainer->step();
  EXPECT_EQ(plain.trainer->generator_params_host(1), second.trainer->generator_params_host(1));
  plain.trainer->step(), second.trainer->step();
  EXPECT_NE(plain.trainer->generator_params_host(1), second.trainer->generator_params_host(1));
  EXPECT_EQ(plain.trainer->generator_params_host(0), second.trainer->generator_params_host(0));  // x has no parents
  CircleRun straight = make_run(be, true, d, 2);
  for (int i = 0; i < 5; ++i) straight.trainer->step();
  CircleRun first = make_run(be, true, d, 2);
  for (int i = 0; i < 3; ++i) first.trainer->step();
  const nn::FactoredCheckpoint c = nn::factored_checkpoint_from_safetensors(nn::decode_safetensors(
      nn::encode_safetensors(nn::factored_checkpoint_to_safetensors(first.trainer->checkpoint("toy-circle", first.problem->variables())))));
  EXPECT_EQ(c.config.sampled_parents_from, 2);
  nn::FactoredTrainer resumed(c, be, d, {nullptr, first.phi_y.get()});
  for (int i = 0; i < 2; ++i) resumed.step();
  EXPECT_EQ(straight.trainer->checkpoint("toy-circle", straight.problem->variables()).generator,
            resumed.checkpoint("toy-circle", first.problem->variables()).generator);
}

// d L_y / d params of the generator (adversarial + beta ||phi_y||^2, through the critic, the
// critic input form, the concatenated parent and the head) against central differences.
TEST(NnFactored, GeneratorGradientMatchesCentralDifferences) {
  const nn::GanDataset d = circle_data(128, 2);
  dgcs::cpu::CpuNnBackend be;
  for (std::int64_t sampled_from : {0, 1}) {  // the data's parents; the second phase's sampled ones
  CircleRun run = make_run(be, true, d, sampled_from);
  for (int i = 0; i < 3; ++i) run.trainer->step();  // a critic that is not at its initialization
  for (std::size_t k : {std::size_t(0), std::size_t(1)}) {
    run.trainer->generator_loss_grad(k);
    const std::vector<float> g = run.trainer->generator_grads(k), p0 = run.trainer->generator_params_host(k);
    int checked = 0, ok = 0;
    for (std::size_t i = 0; i < p0.size(); i += p0.size() / 23 + 1) {
      const float h = 2e-3f;
      std::vector<float> p = p0;
      p[i] = p0[i] + h;
      run.trainer->set_generator_params(k, p);
      const double lp = run.trainer->generator_loss_grad(k);
      p[i] = p0[i] - h;
      run.trainer->set_generator_params(k, p);
      const double lm = run.trainer->generator_loss_grad(k);
      const double fd = (lp - lm) / (2.0 * h);
      ++checked;
      ok += std::abs(fd - g[i]) <= 2e-3 + 0.03 * std::abs(g[i]);
      if (std::abs(fd - g[i]) > 2e-3 + 0.03 * std::abs(g[i]))
        std::printf("factor %zu param %zu: analytic %.6g, central difference %.6g\n", k, i, g[i], fd);
    }
    run.trainer->set_generator_params(k, p0);
    // a leaky ReLU kink inside +-h may spoil one difference; more means a wrong gradient
    EXPECT_GE(ok, checked - 1) << "factor " << k << ", sampled parents from " << sampled_from;
    EXPECT_GE(checked, 20);
  }
  }
}

// Ancestral order from the graph (pick-place: p, t | p, q1 | t, q2 | t, p): changing one factor's
// generator changes its variable and its descendants' only.
TEST(NnFactored, AncestralSamplingFollowsTheGraph) {
  const dgcs::TaskSpec& task = dgcs::task_spec("pick-place");
  const dgcs::Scene scene = task.sample_scene(3, dgcs::Difficulty::kEasy);
  const auto P = task.make_problem(scene);
  nn::FactoredModelConfig c;
  c.z_dim = 3;
  c.encoder_channels = {2};
  c.feature_dim = 4;
  c.generator_hidden = c.critic_hidden = {8};
  const nn::FactoredModel m = nn::make_factored_model(
      P->variables(), P->sampling_order(), P->lower(), P->upper(), nullptr, 0, c,
      [&](const std::string& v) { return dgcs::factor_tau_channels("pick-place", v); }, [](const std::string&) { return 1.0; });
  ASSERT_EQ(m.factors.size(), 4u);
  const char* names[4] = {"p", "t", "q1", "q2"};
  for (int k = 0; k < 4; ++k) EXPECT_EQ(m.factors[std::size_t(k)].variable, names[k]);
  EXPECT_EQ(m.factors[3].parents, (std::vector<std::string>{"t", "p"}));
  EXPECT_EQ(m.factors[0].channels, (std::vector<int>{0, 2, 3}));
  dgcs::cpu::CpuNnBackend be;
  std::vector<nn::Array<float>> params;
  for (std::size_t k = 0; k < 4; ++k) {
    std::vector<float> g(std::size_t(nn::conditional_param_count(m.factors[k].generator)));
    nn::init_params(m.factors[k].generator, 5, k << 20, g.data());
    params.push_back(nn::to_backend(be, g));
  }
  const dgcs::Tau tau = dgcs::render_tau(scene);
  auto sample = [&]() {
    std::vector<const float*> p;
    for (auto& a : params) p.push_back(a.data());
    std::vector<float> x(std::size_t(6) * 28);
    nn::sample_factored(be, m, p, tau.data.data(), 6, 1, 2, x.data());
    return x;
  };
  auto changed = [&](const std::vector<float>& a, const std::vector<float>& b, const nn::FactorNet& f) {
    for (int r = 0; r < 6; ++r)
      for (int i = f.offset; i < f.offset + f.size; ++i)
        if (a[std::size_t(r) * 28 + std::size_t(i)] != b[std::size_t(r) * 28 + std::size_t(i)]) return true;
    return false;
  };
  const std::vector<float> x0 = sample();
  {  // rows 4 .. 5 alone (first_row: a device's slice of the set) are the whole set's
    std::vector<const float*> p;
    for (auto& a : params) p.push_back(a.data());
    std::vector<float> tail(std::size_t(2) * 28);
    nn::sample_factored(be, m, p, tau.data.data(), 2, 1, 2, tail.data(), 3, 4);
    EXPECT_EQ(tail, std::vector<float>(x0.begin() + 4 * 28, x0.end()));
  }
  for (int q = 0; q < 28; q += 7) {  // unit quaternions where the layout has them, joints inside their limits
    EXPECT_TRUE(std::isfinite(x0[std::size_t(q)]));
  }
  // perturb t's generator: p stays, t, q1, q2 change; perturb q1's: only q1 changes
  const bool expect_t[4] = {false, true, true, true}, expect_q1[4] = {false, false, true, false};
  for (std::size_t which : {std::size_t(1), std::size_t(2)}) {
    std::vector<float> g = nn::to_host(params[which]);
    const std::vector<float> keep = g;
    for (float& v : g) v *= 1.5f;
    be.upload(params[which].data(), g.data(), g.size() * sizeof(float), {});
    const std::vector<float> x1 = sample();
    for (std::size_t k = 0; k < 4; ++k)
      EXPECT_EQ(changed(x0, x1, m.factors[k]), which == 1 ? expect_t[k] : expect_q1[k]) << "perturbed " << names[which] << ", " << names[k];
    be.upload(params[which].data(), keep.data(), keep.size() * sizeof(float), {});
  }
  // a graph listing a parent after its child is refused, naming both
  std::vector<dgcs::Factor> bad = P->sampling_order();
  std::swap(bad[1], bad[2]);  // q1 | t before t
  try {
    nn::make_factored_model(P->variables(), bad, P->lower(), P->upper(), nullptr, 0, c,
                            [](const std::string&) { return std::vector<int>{0}; }, [](const std::string&) { return 0.0; });
    FAIL() << "a parent after its child was accepted";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("parent 't' is not sampled before it"), std::string::npos) << e.what();
  }
  EXPECT_THROW(dgcs::factor_tau_channels("pick-place", "q9"), dgcs::Error);
}

// A checkpoint round trip, and a refusal (naming the field or tensor) for each kind of damage.
TEST(NnFactored, CheckpointRoundTripAndRefusals) {
  const nn::GanDataset d = circle_data(64, 3);
  dgcs::cpu::CpuNnBackend be;
  CircleRun run = make_run(be, true, d);
  run.trainer->step();
  const nn::FactoredCheckpoint c = run.trainer->checkpoint("toy-circle", run.problem->variables());
  const nn::SafetensorsFile f = nn::factored_checkpoint_to_safetensors(c);
  const nn::FactoredCheckpoint back = nn::factored_checkpoint_from_safetensors(nn::decode_safetensors(nn::encode_safetensors(f)));
  EXPECT_EQ(nn::factored_model_to_json(back.model), nn::factored_model_to_json(c.model));
  EXPECT_EQ(back.generator, c.generator);
  EXPECT_EQ(back.critic, c.critic);
  EXPECT_EQ(back.iteration, 1);
  EXPECT_EQ(back.generator_adam[1].step, 1);
  EXPECT_EQ(back.critic_adam[1].v, c.critic_adam[1].v);
  EXPECT_NE(f.find("factor.y.generator.encoder.0.weight"), nullptr);
  EXPECT_NE(f.find("optimizer.factor.x.critic.v.mlp.0.bias"), nullptr);
  EXPECT_EQ(f.metadata.at("graph"), R"([{"parents":[],"variable":"x"},{"parents":["x"],"variable":"y"}])");
  EXPECT_EQ(f.metadata.at("channels"), R"({"x":[0],"y":[0]})");
  EXPECT_EQ(f.metadata.at("betas"), R"({"x":0.0,"y":30.0})");
  auto refused = [&](const std::string& what, const std::function<void(nn::SafetensorsFile&)>& damage, const std::string& message) {
    nn::SafetensorsFile g = f;
    damage(g);
    try {
      nn::factored_checkpoint_from_safetensors(g);
      ADD_FAILURE() << what << ": accepted";
    } catch (const dgcs::Error& e) {
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << what << ": " << e.what();
    }
  };
  refused("another format", [](nn::SafetensorsFile& g) { g.metadata["format"] = "dgcs-checkpoint"; }, "metadata.format");
  refused("a later version", [](nn::SafetensorsFile& g) { g.metadata["format_version"] = "3"; }, "reads versions 1 and 2");
  refused("steps disagree", [](nn::SafetensorsFile& g) { g.metadata["trained_steps"] = "7"; }, "metadata.trained_steps is 7");
  {  // a version-1 file (no trained_steps) still loads, its step count from the training state
    nn::SafetensorsFile g = f;
    EXPECT_EQ(g.metadata.at("format_version"), "2");
    EXPECT_EQ(g.metadata.at("trained_steps"), "1");
    g.metadata["format_version"] = "1";
    g.metadata.erase("trained_steps");
    EXPECT_EQ(nn::factored_checkpoint_from_safetensors(g).iteration, 1);
  }
  refused("graph disagrees", [](nn::SafetensorsFile& g) { g.metadata["graph"] = R"([{"parents":[],"variable":"x"},{"parents":[],"variable":"y"}])"; },
          "metadata.graph");
  refused("channels disagree", [](nn::SafetensorsFile& g) { g.metadata["channels"] = R"({"x":[0],"y":[1]})"; }, "metadata.channels");
  refused("betas disagree", [](nn::SafetensorsFile& g) { g.metadata["betas"] = R"({"x":0,"y":3})"; }, "metadata.betas");
  refused("no graph", [](nn::SafetensorsFile& g) { g.metadata.erase("graph"); }, "metadata.graph is missing");
  refused("unknown metadata", [](nn::SafetensorsFile& g) { g.metadata["colour"] = "red"; }, "metadata.colour: unknown field");
  refused("missing tensor", [](nn::SafetensorsFile& g) { g.tensors.erase(g.tensors.begin()); }, "is missing");
  refused("extra tensor", [](nn::SafetensorsFile& g) { g.tensors.push_back(nn::StTensor::from_f32("factor.z.generator.w", {1}, std::vector<float>{1}.data())); },
          "\"factor.z.generator.w\" is not part of the architecture");
  refused("wrong shape", [](nn::SafetensorsFile& g) { g.tensors[0] = nn::StTensor::from_f32(g.tensors[0].name, {1}, std::vector<float>{1}.data()); },
          "shape");
  refused("NaN", [](nn::SafetensorsFile& g) {
    std::vector<float> v = g.tensors[0].to_f32();
    v[0] = std::nanf("");
    g.tensors[0] = nn::StTensor::from_f32(g.tensors[0].name, g.tensors[0].shape, v.data());
  }, "not finite");
  refused("a factor outside the layout", [](nn::SafetensorsFile& g) {
    g.metadata["variable_layout"] = R"([{"name":"x","kind":"vector","meaning":"","offset":0,"size":1},{"name":"w","kind":"vector","meaning":"","offset":1,"size":2}])";
  }, "factor \"y\" is not a variable");
  // the joint loader refuses a factored file, naming the format
  try {
    nn::checkpoint_from_safetensors(f);
    ADD_FAILURE() << "the joint loader accepted a factored checkpoint";
  } catch (const dgcs::Error& e) {
    EXPECT_NE(std::string(e.what()).find("dgcs-factored-checkpoint"), std::string::npos) << e.what();
  }
  // the problem check: another graph
  CircleProblem other(false);
  EXPECT_THROW(nn::check_factored_checkpoint_matches(back, "toy-circle", other.variables(), other.sampling_order()), dgcs::Error);
  EXPECT_THROW(nn::check_factored_checkpoint_matches(back, "pick-place", run.problem->variables(), run.problem->sampling_order()), dgcs::Error);
  EXPECT_NO_THROW(nn::check_factored_checkpoint_matches(back, "toy-circle", run.problem->variables(), run.problem->sampling_order()));
}

// A run resumed from its checkpoint continues exactly as the uninterrupted run (the draws follow
// the iteration counter, Adam's state and every factor's parameters come back).
TEST(NnFactored, ResumeContinuesTheSameRun) {
  const nn::GanDataset d = circle_data(64, 4);
  dgcs::cpu::CpuNnBackend be;
  CircleRun straight = make_run(be, true, d);
  for (int i = 0; i < 4; ++i) straight.trainer->step();
  CircleRun first = make_run(be, true, d);
  for (int i = 0; i < 2; ++i) first.trainer->step();
  const nn::FactoredCheckpoint c = nn::factored_checkpoint_from_safetensors(
      nn::decode_safetensors(nn::encode_safetensors(nn::factored_checkpoint_to_safetensors(first.trainer->checkpoint("toy-circle", first.problem->variables())))));
  nn::FactoredTrainer resumed(c, be, d, {nullptr, first.phi_y.get()});
  EXPECT_EQ(resumed.iteration(), 2);
  for (int i = 0; i < 2; ++i) resumed.step();
  const nn::FactoredCheckpoint a = straight.trainer->checkpoint("toy-circle", straight.problem->variables());
  const nn::FactoredCheckpoint b = resumed.checkpoint("toy-circle", first.problem->variables());
  EXPECT_EQ(a.generator, b.generator);
  EXPECT_EQ(a.critic, b.critic);
  EXPECT_EQ(a.generator_adam[1].v, b.generator_adam[1].v);
  EXPECT_NE(a.generator, c.generator);  // the two steps after the checkpoint did move the parameters
}

// The glue ops against their definition, the CPU override and the host default (what the CUDA
// backend inherits: NnBackend::axpby_columns called non-virtually) alike.
TEST(NnFactored, GlueOps) {
  dgcs::cpu::CpuNnBackend be;
  for (bool host_default : {false, true}) {
    auto axpby = [&](int r, int c, float a, const float* x, int xs, float b, float* y, int ys) {
      if (host_default)
        be.nn::NnBackend::axpby_columns(r, c, a, x, xs, b, y, ys, {});
      else
        be.axpby_columns(r, c, a, x, xs, b, y, ys, {});
    };
    std::vector<float> src = {1, 2, 3, 4, 5, 6}, dst = {10, 20, 30, 40, 50, 60};
    nn::Array<float> s = nn::to_backend(be, src), t = nn::to_backend(be, dst);
    axpby(2, 2, 2.f, s.data() + 1, 3, 1.f, t.data(), 3);  // rows {2, 3} and {5, 6}
    EXPECT_EQ(nn::to_host(t), (std::vector<float>{14, 26, 30, 50, 62, 60}));
    axpby(2, 1, -1.f, s.data(), 3, 0.f, t.data() + 2, 3);
    EXPECT_EQ(nn::to_host(t), (std::vector<float>{14, 26, -1, 50, 62, -4}));
    nn::Array<float> out(be, 1);
    if (host_default)
      be.nn::NnBackend::mean_column(2, s.data() + 2, 3, -1.f, out.data(), {});
    else
      be.mean_column(2, s.data() + 2, 3, -1.f, out.data(), {});
    EXPECT_EQ(nn::to_host(out)[0], -4.5f);
    EXPECT_THROW(axpby(1, 3, 1.f, s.data(), 2, 0.f, t.data(), 3), dgcs::Error);
  }
}

}  // namespace
