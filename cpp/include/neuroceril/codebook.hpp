// Code books: the patterns that stand for symbols, and the generator of fresh ones.
#pragma once

#include "neuroceril/core.hpp"
#include "neuroceril/spectrum.hpp"

#include <memory>
#include <optional>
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
//   Random: independent random patterns, stored densely (any size).
//   Hadamard: Sylvester-Hadamard rows 1, 2, ... in order (one block, a power of two).
//   Orthogonal: Walsh-Hadamard rows inside M blocks (optionally after a seeded random
//     sign flip per unit, which makes them look random), handed out in a seeded random
//     order; every register of a pattern space shares them. Heaviside regions get one
//     whole block per symbol (block masks).
// Hadamard and Orthogonal regions keep their states as spectra (spectrum.hpp).
enum class CodeKind { Random, Hadamard, Orthogonal };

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

// A pattern space ran out of orthogonal patterns: the network is too small for its program.
struct CapacityError : SelfCheckError {
    using SelfCheckError::SelfCheckError;
};

// Maps symbols to patterns and decodes any state to its nearest symbol. One code book
// may be shared by all the registers of a pattern space.
class Codebook {
public:
    Codebook() = default;
    // Dense patterns (CodeKind::Random, or explicit patterns only).
    Codebook(int n, Activation act, CodeKind kind, double lambda, double pad);
    // Spectral patterns in `basis` (CodeKind::Hadamard or Orthogonal); `order` is the
    // sequence in which rows (sign, tanh) or blocks (heaviside) are handed out.
    Codebook(std::shared_ptr<const Basis> basis, Activation act, CodeKind kind, double pad, std::vector<int> order,
             std::string space);

    int size() const { return static_cast<int>(symbols_.size()); }
    bool contains(const std::string& s) const { return index_.count(s) != 0; }
    int index(const std::string& s) const;  // throws UnknownName
    const std::string& symbol(int i) const { return symbols_.at(i); }
    const std::vector<std::string>& symbols() const { return symbols_; }
    const std::string& space() const { return space_; }
    bool spectral() const { return basis_ != nullptr; }
    const Basis* basis() const { return basis_.get(); }
    // Adds a symbol with a generated pattern (or returns the existing index).
    int add(const std::string& s, Rng& rng);
    // Adds (or replaces) a symbol with an explicit pattern.
    int add(const std::string& s, const VecRef& pattern);
    int add(const std::string& s, const Spec& pattern);
    // A fresh pattern not given to any symbol (a new memory); throws CapacityError when
    // an orthogonal space is full.
    Vec fresh(Rng& rng);
    Spec fresh_spec();
    // Orthogonal patterns still free (-1 for random codes: no hard limit).
    int free_patterns() const;
    Vec pattern(int i) const;
    Vec pattern(const std::string& s) const { return pattern(index(s)); }
    const Spec& spec(int i) const;
    // The nearest symbol by cosine similarity and that similarity; (-1, 0) if none
    // overlaps the state.
    std::pair<int, float> decode(const VecRef& x) const;
    std::pair<int, float> decode(const Spec& x) const;
    // The cosine similarity of x with symbol i's pattern (0 for a zero vector).
    float similarity(int i, const VecRef& x) const;
    float similarity(int i, const Spec& x) const;
    const Mat& patterns() const { return patterns_; }
    // Symbolic networks keep only names (and explicitly given patterns), so a large
    // emulated region costs no pattern storage.
    void set_names_only(bool v) { names_only_ = v; }
    bool names_only() const { return names_only_; }
    // Symbolic mode: fresh ids for memories made at run time, shared by the space.
    int next_runtime() { return next_runtime_++; }
    // The separated layout: from the mark on, the fresh patterns handed out (memories
    // made at run time) are noted, and forget_short_term() hands them out again, in the
    // same order, before any unused one; symbols keep their patterns. Symbolic ids
    // restart at the mark.
    void mark_long_term();
    void forget_short_term();

private:
    int add_name(const std::string& s);
    int take_slot();
    Spec slot_spec(int slot) const;
    void index_spec(int i);

    int n_ = 0;
    Activation act_ = Activation::Sign;
    CodeKind kind_ = CodeKind::Random;
    double lambda_ = 0.5, pad_ = 1.0;
    std::string space_;
    std::vector<std::string> symbols_;
    std::unordered_map<std::string, int> index_;
    Mat patterns_;     // dense: n x capacity, first size() columns used
    Vec norms_;        // |pattern|, for cosine decoding
    bool names_only_ = false;
    std::unordered_map<int, Vec> explicit_;  // names-only mode: patterns given by the caller
    int next_runtime_ = 0, mark_runtime_ = 0;
    // Spectral
    std::shared_ptr<const Basis> basis_;
    std::vector<Spec> specs_;
    std::vector<double> spec_norms_;
    std::vector<int> order_;
    std::size_t next_slot_ = 0;
    std::vector<int> fresh_since_mark_, recycled_;  // slots of fresh patterns, to reuse
    std::size_t recycled_pos_ = 0;
    std::unordered_map<int, std::vector<int>> by_row_;  // coefficient row (or block for masks) -> symbols
    // decode's list of symbols already compared, kept between calls: the self-check
    // decodes every decision, and a fresh list allocated on each.
    mutable std::vector<int> seen_;
};

}  // namespace nc
