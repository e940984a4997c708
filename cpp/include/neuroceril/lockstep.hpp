// Check mode: a neural network and its symbolic emulation stepped together.
#pragma once

#include "neuroceril/network.hpp"

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace nc {

// Where the neural network first disagreed with the emulator.
struct Mismatch {
    long long timestep = 0;
    std::string region;    // a region's name, "gates" or "output"
    std::string neural, emulated;
    float similarity = 0.0f;
};

struct LockstepResult {
    long long steps = 0;
    StopReason reason = StopReason::MaxSteps;
    std::vector<Output> outputs;  // what the emulator printed (equal to the network's)
    std::optional<Mismatch> mismatch;
};

// Two networks built from one description, one neural and one symbolic. Every
// timestep both controllers must open the same gates; afterwards every region of the
// neural network (but `skip`) must decode to the emulator's symbol: similarity >= sure
// with it, or the nearest symbol above `threshold` being it. A state the emulator calls
// junk is not compared (no decision of the machine may rest on it; one that does
// diverges the controller). A fresh memory the emulator names ("#n") takes that name in
// the neural code book of its space, so later states decode to the same name.
class Lockstep {
public:
    Lockstep(Network& neural, Network& emulated, std::vector<std::string> skip, float sure = 0.8f,
             float threshold = 0.5f);

    void feed(const std::vector<std::string>& inputs);
    // Steps until a halt, max_steps, a read with no input left (before that step) or the
    // first mismatch (after which it does not step again).
    LockstepResult run(long long max_steps);
    long long steps() const { return steps_; }
    const std::optional<Mismatch>& mismatch() const { return mismatch_; }

private:
    void compare_regions();
    void name_fresh_memories(const std::vector<int>& gates);

    Network& neural_;
    Network& emul_;
    std::vector<int> compared_;
    float sure_, threshold_;
    long long steps_ = 0;
    std::optional<Mismatch> mismatch_;
};

// How far two networks with the same regions (one description built twice, e.g. in two
// weight representations) are apart now: per region, in order, the largest |a_i - b_i|
// of their outputs, exactly 0 where equal (two spectral regions: equal coefficients;
// else compared unit by unit). ShapeError if the regions differ in name or size.
std::vector<std::pair<std::string, double>> state_difference(Network& a, Network& b);

}  // namespace nc
