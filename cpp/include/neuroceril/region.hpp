// Regions: populations of units with an activation function, a code book of symbols,
// and the three states the machine reads and writes (input, output, stash).
#pragma once

#include "neuroceril/codebook.hpp"
#include "neuroceril/spectrum.hpp"

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace nc {

struct RegionSpec {
    std::string name;
    int size = 0;
    Activation activation = Activation::Sign;
    double lambda = 0.1;      // Heaviside: fraction of units on in generated patterns
    double threshold = 0.5;   // Heaviside: output is 1 where input > threshold
    double pad = 0.9999;      // Tanh: pattern magnitude
    double gain = 1.0;        // recurrent gain applied to undriven units each cycle
    CodeKind code = CodeKind::Random;
    std::string space;        // regions of one space share their code book (and basis)
    int blocks = 1;           // Orthogonal codes: blocks of the spectral basis
    bool flips = false;       // Orthogonal sign codes: a seeded random sign flip per unit
};

// Symbolic ids: a state in symbolic (emulated) mode is a code book index, a runtime id
// (a fresh memory made by noise), or one of these markers.
constexpr int kJunk = -1;           // a state no learned association explains
constexpr int kAbsent = -3;         // "this source contributes nothing" in flashed keys
constexpr int kNoInput = -4;        // no drive pending this timestep
constexpr int kRuntimeBase = 1 << 24;

// A region owns its state vectors. A dense region's storage never moves after
// construction, so Python can hold numpy views of it. A spectral region (Hadamard or
// Orthogonal code) holds its states as spectra and writes the unit vectors out when
// they are asked for.
class Region {
public:
    Region(const RegionSpec& spec, std::shared_ptr<Codebook> codebook);
    Region(const Region&) = delete;
    Region& operator=(const Region&) = delete;

    const RegionSpec& spec() const { return spec_; }
    const std::string& name() const { return spec_.name; }
    int size() const { return spec_.size; }
    Activation activation() const { return spec_.activation; }
    bool discrete() const { return spec_.activation != Activation::Tanh; }
    bool spectral() const { return basis_ != nullptr; }
    const Basis* basis() const { return basis_; }

    const Vec& input() const;
    const Vec& output() const;
    const Vec& stash() const;
    const Spec& output_spec() const;
    const Spec& stash_spec() const;
    Codebook& codebook() { return *codebook_; }
    const Codebook& codebook() const { return *codebook_; }
    const std::shared_ptr<Codebook>& shared_codebook() const { return codebook_; }
    // Changes whenever the output does (caches of derived quantities key on it).
    uint64_t version() const { return version_; }

    // Adds `x` to the input of the units where `mask` is non-zero (all units if null)
    // and marks them driven for the next cycle.
    void drive(const VecRef& x, const Vec* mask = nullptr);
    // Adds scale * s (coefficients) to the input of a spectral region (all units driven).
    void drive_spec(const Spec& s, float scale = 1.0f);
    // Replaces the input of every unit with x and marks all units driven.
    void clamp(const VecRef& x);
    void clamp_spec(const Spec& s);
    // Validates x for this activation (finite, bipolar / binary for discrete regions).
    void set_output(const VecRef& x);
    void set_output_spec(const Spec& s);
    void set_stash(const VecRef& x);
    void set_stash_spec(const Spec& s);
    // Engine-internal: x is already a valid state of this region.
    void assign_output(const VecRef& x);
    void stash_output();
    // Driven units take f(input); undriven units take f(gain * output), which holds a
    // discrete state unchanged. Clears the input. Returns true if the output changed.
    bool cycle();
    // Applies the activation function to h (used by converge).
    void activate_into(const VecRef& h, Vec& out) const;
    // The activation applied to a spectrum, block by block: exact (see region.cpp).
    Spec activate_spec(const Spec& h) const;
    // The same into `out` (replaced, its storage reused; not h itself).
    void activate_spec_into(const Spec& h, Spec& out) const;
    // The learning target whose image under f is the pattern t (atanh for Tanh).
    Vec target_preactivation(const VecRef& t) const;
    Spec target_preactivation(const Spec& t) const;
    // The same into `out` (replaced, its storage reused; not t itself).
    void target_preactivation_into(const Spec& t, Spec& out) const;
    bool any_driven() const { return any_driven_; }

    // Symbolic mode. The state is one id; a second, different drive in one timestep is
    // an error, because the emulator cannot represent a superposition of two patterns.
    int state_id() const { return sym_id_; }
    int stash_id() const { return sym_stash_; }
    void set_state_id(int id) { sym_id_ = id; }
    void set_stash_id(int id) { sym_stash_ = id; }
    void stash_state_id() { sym_stash_ = sym_id_; }
    void drive_id(int id);
    bool cycle_id();
    int fresh_id() { return kRuntimeBase + codebook_->next_runtime(); }
    // The printable name of a symbolic id: its symbol, "#n" for runtime ids, "?" for junk.
    std::string id_name(int id) const;

private:
    bool cycle_dense();
    // A spectral region's unit vectors, allocated on first use.
    void alloc_units() const;
    bool cycle_spectral();
    // Spectral region driven through dense vectors: continue in unit space this step.
    void to_dense_input();
    // f applied to an odd function per block, into `out` (not h): exact for blocks
    // holding one coefficient.
    void map_odd_into(const Spec& h, float (*f)(float, float), float arg, Spec& out) const;
    // Makes next_s_ the output (the old output's storage goes to next_s_ for reuse).
    void adopt_output_spec();

    RegionSpec spec_;
    std::shared_ptr<Codebook> codebook_;
    const Basis* basis_ = nullptr;
    // Dense state (every region); for a spectral region these are caches of the spectra
    // unless `dense_in_` says the input arrived as units.
    mutable Vec input_, output_, stash_;
    mutable std::vector<uint8_t> driven_;
    bool any_driven_ = false;
    bool all_driven_ = false;
    // Spectral state
    mutable Spec out_s_, stash_s_;
    mutable bool out_units_ok_ = true, out_spec_ok_ = true, stash_units_ok_ = true, stash_spec_ok_ = true;
    // Invariant for a spectral region: out_spec_ok_ || out_units_ok_ (likewise the stash).
    SpecAccum in_acc_;
    Spec in_buf_;  // the pending input taken out of in_acc_ by a cycle (reused storage)
    Spec next_s_;  // a cycle's new state, before it becomes out_s_ (reused storage)
    // Scratch of the activations on spectra, kept so the hot loop does not allocate (a
    // Region is used by one thread at a time, as its state already requires).
    mutable std::vector<BlockRange> ranges_;
    mutable std::vector<float> units_;
    // The same for a dense region: drive_spec's input as units, a cycle's next state.
    Vec units_in_, next_units_;
    bool dense_in_ = false;
    uint64_t version_ = 0;
    int sym_id_ = kJunk, sym_stash_ = kJunk, sym_pending_ = kNoInput;
};

}  // namespace nc
