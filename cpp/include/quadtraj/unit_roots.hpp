// Real roots on [0, 1] of many polynomials, by Bernstein subdivision (no Python here).
//
// A polynomial p(s) = sum_j c_j s^j of degree d is written in the Bernstein basis of [0, 1];
// the number of sign changes V of its Bernstein coefficients on an interval bounds the
// number of its roots inside (Descartes' rule, zeros skipped), with the same parity. An
// interval with V = 0 holds no root; with V = 1 and end values of opposite signs it holds
// exactly one, refined by the Illinois method on the interval's own Bernstein form (on
// values above its rounding level, so that the bracket keeps the root); any other is halved
// by de Casteljau's algorithm. An interval whose coefficients are all at the rounding level of
// the polynomial (a cluster of roots, or a polynomial that is zero there up to rounding)
// is not halved further: its midpoint is reported as a candidate, within half its width of
// every root inside (placed at a sign change of the evaluated polynomial, when its ends
// differ in sign). Exact zeros at s = 0, at s = 1 and at a halving point are roots.
// So every sign change of p in [0, 1] is reported, and nothing is reported where the
// coefficients prove p has one sign.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

namespace quadtraj::roots {

// Deepest halving: intervals of width 2^-52 are reported as candidates.
inline constexpr int kMaxDepth = 52;
// A bracket this narrow whose inside value is at Horner's rounding level gives the root.
inline constexpr double kAccept = 1e-10;

class UnitRoots {
public:
    // Roots of p (coefficients c[0..m], ascending) in [0, 1], ascending, into out[0..cap);
    // returns how many (at most cap; the rest of out is left as it was).
    std::size_t solve(const double* c, std::size_t m, double* out, std::size_t cap) {
        std::size_t d = m;
        while (d > 0 && c[d] == 0.0) --d;
        out_ = out;
        cap_ = cap;
        count_ = 0;
        double scale = 0.0;
        for (std::size_t j = 0; j <= d; ++j) scale = std::max(scale, std::fabs(c[j]));
        if (d == 0 || scale == 0.0) return 0;  // a non-zero constant, or zero: no isolated root
        d_ = d;
        const std::size_t need = static_cast<std::size_t>(2 * (kMaxDepth + 2)) * (d + 1);
        if (work_.size() < need) work_.resize(need);
        tmp_.resize(d + 1);
        binom_.resize(d + 1);
        binom_[0] = 1.0;
        for (std::size_t k = 1; k <= d; ++k)
            binom_[k] = binom_[k - 1] * static_cast<double>(d - k + 1) / static_cast<double>(k);
        double* b = work_.data();
        bernstein(c, b);
        double top = 0.0;
        for (std::size_t k = 0; k <= d; ++k) top = std::max(top, std::fabs(b[k]));
        double total = 0.0;
        for (std::size_t j = 0; j <= d; ++j) total += std::fabs(c[j]);
        // the rounding bound of the Bernstein coefficients: conversion, one averaging per halving
        const double eps = std::numeric_limits<double>::epsilon();
        noise_ = 2.0 * eps * (static_cast<double>(d + 1) * total + kMaxDepth * top);
        if (c[0] == 0.0) push(0.0);
        isolate(b, 0.0, 1.0, 0);
        if (b[d] == 0.0) push(1.0);
        return count_;
    }

private:
    // Bernstein coefficients on [0, 1]: b_k = sum_{j <= k} C(k, j) (c_j / C(d, j)), with
    // C(k, j) from Pascal's triangle row by row.
    void bernstein(const double* c, double* b) {
        const std::size_t d = d_;
        scaled_.resize(d + 1);
        pascal_.assign(d + 1, 0.0);
        for (std::size_t j = 0; j <= d; ++j) scaled_[j] = c[j] / binom_[j];
        pascal_[0] = 1.0;
        for (std::size_t k = 0; k <= d; ++k) {
            double sum = 0.0;
            for (std::size_t j = 0; j <= k; ++j) sum += pascal_[j] * scaled_[j];
            b[k] = sum;
            if (k < d)
                for (std::size_t j = k + 1; j > 0; --j) pascal_[j] += pascal_[j - 1];
        }
    }

    // p at u in [0, 1] of the interval whose Bernstein coefficients are b (the VS scheme:
    // Horner's in u / (1 - u) or (1 - u) / u, error about (d + 1) eps max |b_k|).
    double bern(const double* b, double u) const {
        const std::size_t d = d_;
        double v;
        if (u <= 0.5) {
            const double t = u / (1.0 - u);
            v = b[d];
            for (std::size_t k = d; k-- > 0;) v = v * t + b[k] * binom_[k];
            return v * std::pow(1.0 - u, static_cast<double>(d));
        }
        const double t = (1.0 - u) / u;
        v = b[0];
        for (std::size_t k = 1; k <= d; ++k) v = v * t + b[k] * binom_[k];
        return v * std::pow(u, static_cast<double>(d));
    }

    void push(double s) {
        if (count_ < cap_ && (count_ == 0 || out_[count_ - 1] != s)) out_[count_++] = s;
    }

    // b: Bernstein coefficients of p on [a, a + w]; children are written one level deeper.
    void isolate(const double* b, double a, double w, int depth) {
        if (count_ >= cap_) return;
        int changes = 0;
        double last = 0.0;
        bool small = true;
        for (std::size_t k = 0; k <= d_; ++k) {
            if (std::fabs(b[k]) > noise_) small = false;
            if (b[k] == 0.0) continue;
            if (last != 0.0 && (b[k] > 0.0) != (last > 0.0)) ++changes;
            last = b[k];
        }
        if (changes == 0) return;
        if (small || depth >= kMaxDepth) {
            push(a + w * candidate(b));
            return;
        }
        if (changes == 1 && b[0] != 0.0 && b[d_] != 0.0 && refine(b, a, w)) return;
        // level L + 1 holds the two halves; their own halves go one level deeper
        double* left = work_.data() + static_cast<std::size_t>(2 * (depth + 1)) * (d_ + 1);
        double* right = left + (d_ + 1);
        split(b, left, right);
        isolate(left, a, 0.5 * w, depth + 1);
        if (right[0] == 0.0) push(a + 0.5 * w);
        isolate(right, a + 0.5 * w, 0.5 * w, depth + 1);
    }

    // de Casteljau at 1/2: the coefficients on both halves.
    void split(const double* b, double* left, double* right) {
        std::vector<double>& tmp = tmp_;
        std::copy(b, b + d_ + 1, tmp.begin());
        for (std::size_t r = 0; r <= d_; ++r) {
            left[r] = tmp[0];
            right[d_ - r] = tmp[d_ - r];
            for (std::size_t k = 0; k + r < d_; ++k) tmp[k] = 0.5 * (tmp[k] + tmp[k + 1]);
        }
    }

    // The one root inside the interval [a, a + w] (Bernstein coefficients b), where they
    // change sign once, by the Illinois method in the local u in [0, 1]. Only values above
    // the rounding level of the evaluation move the bracket, so the root stays inside it.
    // At a value at that level the points kAccept / 2 to either side decide: a sign change
    // between them holds the root (and the point, at the rounding level, is taken); the
    // same sign on both puts it on one side (there is one root in all). Where they do not decide, or the end values are at the rounding level,
    // false is returned and the caller halves.
    bool refine(const double* b, double a, double w) {
        double top = 0.0;
        for (std::size_t k = 0; k <= d_; ++k) top = std::max(top, std::fabs(b[k]));
        local_noise_ = 4.0 * std::numeric_limits<double>::epsilon() * static_cast<double>(d_ + 1) * top;
        const double accept = kAccept / w;
        double lo = 0.0, hi = 1.0, flo = b[0], fhi = b[d_];
        if (std::fabs(flo) <= local_noise_ || std::fabs(fhi) <= local_noise_ || (flo > 0.0) == (fhi > 0.0))
            return false;
        int side = 0;
        for (int it = 0; it < 200; ++it) {
            double x = (lo * fhi - hi * flo) / (fhi - flo);
            if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
            if (!(x > lo && x < hi)) break;  // the bracket is two adjacent floats
            const double fx = bern(b, x);
            if (std::fabs(fx) <= local_noise_) {  // x is at the rounding level: look beside it
                if (hi - lo <= accept) {
                    push(a + w * x);
                    return true;
                }
                const double l = std::max(lo, x - 0.5 * accept), r = std::min(hi, x + 0.5 * accept);
                const double fl = bern(b, l), fr = bern(b, r);
                if (std::fabs(fl) <= local_noise_ || std::fabs(fr) <= local_noise_) return false;
                if ((fl > 0.0) != (fr > 0.0)) {  // x is in the rounding zone of the root
                    push(a + w * x);
                    return true;
                }
                if ((fl > 0.0) == (flo > 0.0)) {  // one root in all: it lies beyond r
                    lo = r;
                    flo = fr;
                } else {
                    hi = l;
                    fhi = fl;
                }
                side = 0;
                continue;
            }
            if ((fx > 0.0) == (flo > 0.0)) {
                lo = x;
                flo = fx;
                if (side == -1) fhi *= 0.5;  // Illinois: halve the end kept twice
                side = -1;
            } else {
                hi = x;
                fhi = fx;
                if (side == 1) flo *= 0.5;
                side = 1;
            }
        }
        if (hi - lo > accept) return false;
        push(a + w * bisect(b, lo, hi, flo));
        return true;
    }

    // Bisection on the signs of the values in [lo, hi] (local u; f(lo) of sign flo) to
    // adjacent floats: a sign change of the evaluated polynomial, as close to the root as
    // rounding lets anything get.
    double bisect(const double* b, double lo, double hi, double flo) const {
        for (int it = 0; it < 80; ++it) {
            const double mid = 0.5 * (lo + hi);
            if (!(mid > lo && mid < hi)) break;
            const double fm = bern(b, mid);
            if (fm == 0.0) return mid;
            if ((fm > 0.0) == (flo > 0.0))
                lo = mid;
            else
                hi = mid;
        }
        return 0.5 * (lo + hi);
    }

    // The local point reported for an interval that is not halved further: a sign change
    // of the evaluated polynomial inside when its end values differ in sign, else 1/2.
    double candidate(const double* b) const {
        if (b[0] != 0.0 && b[d_] != 0.0 && (b[0] > 0.0) != (b[d_] > 0.0)) return bisect(b, 0.0, 1.0, b[0]);
        return 0.5;
    }

    std::size_t d_ = 0;
    double noise_ = 0.0;
    double local_noise_ = 0.0;
    double* out_ = nullptr;
    std::size_t cap_ = 0;
    std::size_t count_ = 0;
    std::vector<double> work_;
    std::vector<double> tmp_;
    std::vector<double> binom_;  // C(d, k)
    std::vector<double> scaled_;
    std::vector<double> pascal_;
};

}  // namespace quadtraj::roots
