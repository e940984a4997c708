// Regions: populations of units with an activation function, a code book of symbols,
// and the three states the machine reads and writes (input, output, stash).
#pragma once

#include "neuroceril/core.hpp"

#include <random>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace nc {

// Sign: bipolar units (+1 / -1; sign(0) = +1). Heaviside: binary units (1 above
// `threshold`, else 0) holding lambda-sparse masks for context gating. Tanh: graded
// units whose patterns are +-pad, so that learned pre-activations atanh(+-pad) are finite.
enum class Activation { Sign, Heaviside, Tanh };

// How a code book makes patterns for new symbols.
enum class CodeKind { Random, Hadamard };

// Deterministic generator of fresh patterns; every random choice in the engine goes
// through one of these, so a seed fixes a run.
class Rng {
public:
    explicit Rng(uint64_t seed) : gen_(seed) {}
    uint64_t next() { return gen_(); }
    double uniform() { return static_cast<double>(gen_() >> 11) * 0x1.0p-53; }
    // A pattern of n units suited to the activation (bipolar, lambda-sparse binary, +-pad).
    Vec pattern(int n, Activation act, double lambda, double pad);

private:
    std::mt19937_64 gen_;
};

// Sylvester Hadamard row `row` of order n (n a power of two); rows are mutually orthogonal.
Vec hadamard_row(int n, int row);

// Maps symbols to patterns and decodes any state to its nearest symbol.
class Codebook {
public:
    Codebook() = default;
    Codebook(int n, Activation act, CodeKind kind, double lambda, double pad);

    int size() const { return static_cast<int>(symbols_.size()); }
    bool contains(const std::string& s) const { return index_.count(s) != 0; }
    int index(const std::string& s) const;  // throws UnknownName
    const std::string& symbol(int i) const { return symbols_.at(i); }
    const std::vector<std::string>& symbols() const { return symbols_; }
    // Adds a symbol with a generated pattern (or returns the existing index).
    int add(const std::string& s, Rng& rng);
    // Adds (or replaces) a symbol with an explicit pattern.
    int add(const std::string& s, const VecRef& pattern);
    Eigen::Ref<const Vec> pattern(int i) const;
    Eigen::Ref<const Vec> pattern(const std::string& s) const { return pattern(index(s)); }
    // The nearest symbol by cosine similarity and that similarity; ("", 0) if empty.
    std::pair<int, float> decode(const VecRef& x) const;
    // The cosine similarity of x with symbol i's pattern (0 for a zero vector).
    float similarity(int i, const VecRef& x) const;
    const Mat& patterns() const { return patterns_; }
    // Symbolic networks keep only names (and explicitly given patterns), so a large
    // emulated region costs no pattern storage.
    void set_names_only(bool v) { names_only_ = v; }
    bool names_only() const { return names_only_; }

private:
    int n_ = 0;
    Activation act_ = Activation::Sign;
    CodeKind kind_ = CodeKind::Random;
    double lambda_ = 0.5, pad_ = 1.0;
    std::vector<std::string> symbols_;
    std::unordered_map<std::string, int> index_;
    Mat patterns_;     // n x capacity, first size() columns used
    Vec norms_;        // |pattern|, for cosine decoding
    bool names_only_ = false;
    std::unordered_map<int, Vec> explicit_;  // names-only mode: patterns given by the caller
};

struct RegionSpec {
    std::string name;
    int size = 0;
    Activation activation = Activation::Sign;
    double lambda = 0.1;      // Heaviside: fraction of units on in generated patterns
    double threshold = 0.5;   // Heaviside: output is 1 where input > threshold
    double pad = 0.9999;      // Tanh: pattern magnitude
    double gain = 1.0;        // recurrent gain applied to undriven units each cycle
    CodeKind code = CodeKind::Random;
};

// A region owns its state vectors; their storage never moves after construction, so
// Python can hold numpy views of them.
// Symbolic ids: a state in symbolic (emulated) mode is a code book index, a runtime id
// (a fresh memory made by noise), or one of these markers.
constexpr int kJunk = -1;           // a state no learned association explains
constexpr int kAbsent = -3;         // "this source contributes nothing" in flashed keys
constexpr int kNoInput = -4;        // no drive pending this timestep
constexpr int kRuntimeBase = 1 << 24;

class Region {
public:
    explicit Region(const RegionSpec& spec);
    Region(const Region&) = delete;
    Region& operator=(const Region&) = delete;

    const RegionSpec& spec() const { return spec_; }
    const std::string& name() const { return spec_.name; }
    int size() const { return spec_.size; }
    Activation activation() const { return spec_.activation; }
    bool discrete() const { return spec_.activation != Activation::Tanh; }

    Vec& input() { return input_; }
    const Vec& output() const { return output_; }
    const Vec& stash() const { return stash_; }
    Codebook& codebook() { return codebook_; }
    const Codebook& codebook() const { return codebook_; }

    // Adds `x` to the input of the units where `mask` is non-zero (all units if null)
    // and marks them driven for the next cycle.
    void drive(const VecRef& x, const Vec* mask = nullptr);
    // Replaces the input of every unit with x and marks all units driven.
    void clamp(const VecRef& x);
    // Validates x for this activation (finite, bipolar / binary for discrete regions).
    void set_output(const VecRef& x);
    void set_stash(const VecRef& x);
    // Engine-internal: x is already a valid state of this region.
    void assign_output(const VecRef& x) { output_ = x; }
    void stash_output() { stash_ = output_; }
    // Driven units take f(input); undriven units take f(gain * output), which holds a
    // discrete state unchanged. Clears the input. Returns true if the output changed.
    bool cycle();
    // Applies the activation function to h (used by converge).
    void activate_into(const VecRef& h, Vec& out) const;
    // The learning target whose image under f is the pattern t (atanh for Tanh).
    Vec target_preactivation(const VecRef& t) const;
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
    int fresh_id() { return kRuntimeBase + next_runtime_++; }
    // The printable name of a symbolic id: its symbol, "#n" for runtime ids, "?" for junk.
    std::string id_name(int id) const;

private:
    RegionSpec spec_;
    Vec input_, output_, stash_;
    std::vector<uint8_t> driven_;
    bool any_driven_ = false;
    bool all_driven_ = false;
    Codebook codebook_;
    int sym_id_ = kJunk, sym_stash_ = kJunk, sym_pending_ = kNoInput;
    int next_runtime_ = 0;
};

}  // namespace nc
