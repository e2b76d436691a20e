// Solutions drawn over a scene's top view: the robot's collision spheres at the pick and at the
// place, the object where it is placed, and the grasp point.
#pragma once

#include "dgcs/problem/pick_place_problem.h"
#include "dgcs/scenes/scene_picture.h"

namespace dgcs {

// Draws one Pick-and-Place solution x (28 values) in `color`: the arm at q1 faint, at q2
// stronger, spheres drawn from low to high so that what is higher covers what is lower; the
// placed object's footprint; a cross at each TCP.
void draw_pick_place_solution(ScenePicture& picture, const PickPlaceProblem& problem, const double* x, Rgb color);

// A distinct colour for solution i.
Rgb solution_color(int i);

}  // namespace dgcs
