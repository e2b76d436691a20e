// The lanes a constraint template may spread a block's inner loops over (host and device).
//
// A block's costly part is a search for the nearest of many candidates: the arm's ~60 collision
// spheres against a box, sphere pairs of two arms or of one arm, an object's spheres and corners.
// The helpers of mobile_rows.h and pick_place_eval.h take a `Lanes` object and run that search
// lane-strided (candidate i on lane i % count()), then `argmin` combines the lanes' bests: the
// smallest value, ties to the smallest candidate index. That is the serial loop's answer exactly
// (a strict `<` scan keeps the first minimum), and what the winner carries (a gradient, a point)
// is fetched from its lane with `from`, so every lane ends with the serial loop's bits. Then
// every lane computes the same row; a sink that wants the values once hands the other lanes a
// scratch row (the GPU projector's warp sink does: kernels/src/projection_warp.cuh).
//
// SerialLanes (one lane) is what every CPU sink gets: the loops are the plain serial scans.
// A sink chooses its lanes by a member `lanes()`; lanes_of(sink) returns it, or SerialLanes.
// Every lane of a Lanes object must run the template through the same blocks (argmin and from
// are collective): a sink that deals blocks to lanes (LaneSink) has no lanes() and is serial.
#pragma once

#include <type_traits>
#include <utility>

#include "dgcs/math/se3.h"  // DGCS_HD, Vec3

namespace dgcs::blocks {

struct SerialLanes {
  DGCS_HD static constexpr int lane() { return 0; }
  DGCS_HD static constexpr int count() { return 1; }
  // Combines the lanes' (value, index) bests; returns the lane that holds the winner.
  template <class T>
  DGCS_HD int argmin(T&, int&) const { return 0; }
  // v of lane `src`.
  template <class V>
  DGCS_HD V from(const V& v, int) const { return v; }
};

template <class S, class = void>
struct HasLanes : std::false_type {};
template <class S>
struct HasLanes<S, std::void_t<decltype(std::declval<S&>().lanes())>> : std::true_type {};

template <class Sink>
DGCS_HD auto lanes_of(Sink& sink) {
  if constexpr (HasLanes<Sink>::value) {
    return sink.lanes();
  } else {
    (void)sink;
    return SerialLanes{};
  }
}

}  // namespace dgcs::blocks
