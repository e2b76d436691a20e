// Sampling orders other than a problem's own (dgcs/problem/sampling_order.h): every task's own order
// passes the check; the parents parse_sampling_order derives for the task's own sequence are a subset
// of the task's (the smallest set the blocks need) and pass the check; a reordering puts each block
// on its new last-sampled variable; each broken rule is refused with an error naming it.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <memory>
#include <string>

#include "dgcs/error.h"
#include "dgcs/nn/factored_checkpoint.h"
#include "dgcs/problem/sampling_order.h"
#include "dgcs/scenes/task.h"
#include "dgcs/scenes/tasks.h"

using namespace dgcs;

namespace {

// one scene per task (a pick-place scene's sampling takes ~2 s: its solvability check)
const Problem* problem_of(const std::string& task) {
  static std::map<std::string, std::unique_ptr<Problem>> made;
  auto& p = made[task];
  if (!p) p = task_spec(task).make_problem(task_spec(task).sample_scene(3));
  return p.get();
}

std::string error_of(const Problem& P, const std::vector<Factor>& order) {
  try {
    check_sampling_order(P, order);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

std::string parse_error_of(const Problem& P, const std::string& text) {
  try {
    parse_sampling_order(P, text);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

}  // namespace

class SamplingOrder : public ::testing::TestWithParam<std::string> {};

TEST_P(SamplingOrder, TheTasksOwnOrderPassesAndItsDerivedParentsAreASubset) {
  const Problem* P = problem_of(GetParam());
  EXPECT_EQ(error_of(*P, P->sampling_order()), "");
  std::string seq;
  for (const Factor& f : P->sampling_order()) seq += (seq.empty() ? "" : ",") + f.variable;
  const std::vector<Factor> derived = parse_sampling_order(*P, seq);
  ASSERT_EQ(derived.size(), P->sampling_order().size());
  bool some_parent = false;
  for (std::size_t k = 0; k < derived.size(); ++k) {
    const Factor& own = P->sampling_order()[k];
    EXPECT_EQ(derived[k].variable, own.variable);
    for (const std::string& p : derived[k].parents)
      EXPECT_NE(std::find(own.parents.begin(), own.parents.end(), p), own.parents.end())
          << GetParam() << ": derived parent " << p << " of " << own.variable << " is not in the task's graph";
    some_parent = some_parent || !derived[k].parents.empty();
  }
  EXPECT_TRUE(some_parent) << "no block links two variables?";
  EXPECT_EQ(error_of(*P, derived), "");
}

TEST_P(SamplingOrder, BrokenOrdersAreRefusedWithTheRuleNamed) {
  const Problem* P = problem_of(GetParam());
  std::vector<Factor> o = P->sampling_order();
  // a child without its parents: some block then lacks a variable
  std::vector<Factor> orphan = o;
  for (Factor& f : orphan) f.parents.clear();
  EXPECT_TRUE(contains(error_of(*P, orphan), "which is not among its parents")) << error_of(*P, orphan);
  // a parent sampled after its child
  std::vector<Factor> swapped = o;
  std::swap(swapped[0], swapped.back());
  EXPECT_TRUE(contains(error_of(*P, swapped), "not sampled before it")) << error_of(*P, swapped);
  std::vector<Factor> missing(o.begin(), o.end() - 1);
  EXPECT_TRUE(contains(error_of(*P, missing), "'" + o.back().variable + "' is not sampled")) << error_of(*P, missing);
  std::vector<Factor> twice = o;
  twice.push_back(o.back());
  EXPECT_TRUE(contains(error_of(*P, twice), "appears twice")) << error_of(*P, twice);
  std::vector<Factor> unknown = o;
  unknown[0].variable = "no_such";
  EXPECT_TRUE(contains(error_of(*P, unknown), "'no_such' is not a variable")) << error_of(*P, unknown);
  std::vector<Factor> dup_parent = o;
  for (Factor& f : dup_parent)
    if (!f.parents.empty()) {
      f.parents.push_back(f.parents[0]);
      break;
    }
  EXPECT_TRUE(contains(error_of(*P, dup_parent), "twice")) << error_of(*P, dup_parent);
  // parsing: unknown, repeated, empty, missing
  std::string seq;
  for (const Factor& f : o) seq += (seq.empty() ? "" : ",") + f.variable;
  EXPECT_TRUE(contains(parse_error_of(*P, seq + ",zz"), "'zz' is not a variable")) << parse_error_of(*P, seq + ",zz");
  EXPECT_TRUE(contains(parse_error_of(*P, seq + "," + o[0].variable), "appears twice"));
  EXPECT_TRUE(contains(parse_error_of(*P, seq + ",,"), "empty entry"));
  EXPECT_TRUE(contains(parse_error_of(*P, seq + ","), "empty entry")) << parse_error_of(*P, seq + ",");
  EXPECT_TRUE(contains(parse_error_of(*P, o[0].variable), "is not sampled")) << parse_error_of(*P, o[0].variable);
  EXPECT_TRUE(contains(parse_error_of(*P, ""), "empty"));
}

INSTANTIATE_TEST_SUITE_P(Tasks, SamplingOrder, ::testing::ValuesIn(known_tasks()),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string s = i.param;
                           std::replace(s.begin(), s.end(), '-', '_');
                           return s;
                         });

// Pick-and-Place with the pick configuration before the grasp: t | q1 is then forward kinematics,
// and the parents follow the blocks: q1 conditions on nothing (its blocks are its own), t on q1,
// q2 on t and p (the placement's rows), p on nothing.
TEST(SamplingOrderPickPlace, PickConfigurationFirst) {
  const Problem* P = problem_of("pick-place");
  const std::vector<Factor> o = parse_sampling_order(*P, "p, q1, t, q2");
  ASSERT_EQ(o.size(), 4u);
  EXPECT_EQ(o[0].variable, "p");
  EXPECT_TRUE(o[0].parents.empty());
  EXPECT_EQ(o[1].variable, "q1");
  EXPECT_TRUE(o[1].parents.empty()) << sampling_order_text(o);
  EXPECT_EQ(o[2].variable, "t");
  EXPECT_EQ(o[2].parents, (std::vector<std::string>{"q1"})) << sampling_order_text(o);
  EXPECT_EQ(o[3].variable, "q2");
  EXPECT_EQ(o[3].parents, (std::vector<std::string>{"t", "p"})) << sampling_order_text(o);
  EXPECT_EQ(sampling_order_text(o), "p, q1, t|q1, q2|t,p");
}

// Sampling reads the order a checkpoint records: one of another valid order fits, one whose
// recorded graph leaves a block without its variables does not.
TEST(SamplingOrderPickPlace, CheckpointsFitByTheirRecordedOrder) {
  const Problem* P = problem_of("pick-place");
  nn::FactoredCheckpoint ck;
  ck.task = "pick-place";
  ck.variables = P->variables();
  for (const Factor& f : parse_sampling_order(*P, "p,q1,t,q2")) {
    nn::FactorNet n;
    n.variable = f.variable;
    n.parents = f.parents;
    ck.model.factors.push_back(n);
  }
  EXPECT_NO_THROW(nn::check_factored_checkpoint_fits(ck, *P));
  EXPECT_EQ(sampling_order_text(nn::checkpoint_sampling_order(ck)), "p, q1, t|q1, q2|t,p");
  ck.model.factors[2].parents.clear();  // t without q1: the grasp's block lacks q1
  try {
    nn::check_factored_checkpoint_fits(ck, *P);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("is completed by 't' but needs 'q1'"), std::string::npos) << e.what();
  }
  ck.task = "handover";
  EXPECT_THROW(nn::check_factored_checkpoint_fits(ck, *P), Error);
}
