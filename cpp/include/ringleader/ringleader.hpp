// ringleader: the whole core in one include.
#pragma once

#include "ringleader/types.hpp"
#include "ringleader/dynamics.hpp"
#include "ringleader/formation.hpp"
#include "ringleader/ellipse.hpp"
#include "ringleader/obstacle_field.hpp"
#include "ringleader/behaviour.hpp"
#include "ringleader/expression.hpp"
#include "ringleader/leader.hpp"
#include "ringleader/controller.hpp"
#include "ringleader/stepper.hpp"
#include "ringleader/onboard.hpp"
#include "ringleader/wire.hpp"
#include "ringleader/peers.hpp"
#include "ringleader/agreement.hpp"
#include "ringleader/node.hpp"
