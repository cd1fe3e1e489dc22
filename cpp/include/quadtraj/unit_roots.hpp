// Real roots on [0, 1] of many polynomials, by Bernstein subdivision (no Python here).
//
// A polynomial p(s) = sum_j c_j s^j of degree d is written in the Bernstein basis of [0, 1];
// the number of sign changes V of its Bernstein coefficients on an interval bounds the
// number of its roots inside (Descartes' rule, zeros skipped), with the same parity. An
// interval with V = 0 holds no root; with V = 1 and end values of opposite signs it holds
// exactly one, refined by the Illinois method (on values above Horner's rounding level, so
// that the bracket keeps the root); any other is halved by de Casteljau's algorithm. An interval whose coefficients are all at the rounding level of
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
        c_ = c;
        d_ = d;
        work_.assign(static_cast<std::size_t>(2 * (kMaxDepth + 2)) * (d + 1), 0.0);
        tmp_.assign(d + 1, 0.0);
        double* b = work_.data();
        bernstein(c, d, b);
        double top = 0.0;
        for (std::size_t k = 0; k <= d; ++k) top = std::max(top, std::fabs(b[k]));
        double total = 0.0;
        for (std::size_t j = 0; j <= d; ++j) total += std::fabs(c[j]);
        // rounding bounds: of the Bernstein coefficients (conversion, then one averaging per
        // halving) and of Horner's scheme on [0, 1]
        const double eps = std::numeric_limits<double>::epsilon();
        noise_ = 2.0 * eps * (static_cast<double>(d + 1) * total + kMaxDepth * top);
        eval_noise_ = 4.0 * eps * static_cast<double>(d + 1) * total;
        if (c[0] == 0.0) push(0.0);
        isolate(b, 0.0, 1.0, 0);
        if (b[d] == 0.0) push(1.0);
        return count_;
    }

private:
    // Bernstein coefficients on [0, 1]: b_k = sum_{j <= k} C(k, j) / C(d, j) c_j.
    static void bernstein(const double* c, std::size_t d, double* b) {
        // ratio[j] = C(k, j) / C(d, j), updated from k to k + 1 by (k + 1) / (k + 1 - j)
        std::vector<double> ratio(d + 1, 0.0);
        for (std::size_t k = 0; k <= d; ++k) {
            ratio[k] = 1.0;
            for (std::size_t j = 0; j < k; ++j) ratio[j] *= static_cast<double>(k) / static_cast<double>(k - j);
            double sum = 0.0;
            double inv = 1.0;  // 1 / C(d, j)
            for (std::size_t j = 0; j <= k; ++j) {
                sum += ratio[j] * inv * c[j];
                inv *= static_cast<double>(j + 1) / static_cast<double>(d - j);
            }
            b[k] = sum;
        }
    }

    double horner(double s) const {
        double v = c_[d_];
        for (std::size_t j = d_; j-- > 0;) v = v * s + c_[j];
        return v;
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
            push(candidate(a, a + w));
            return;
        }
        if (changes == 1 && b[0] != 0.0 && b[d_] != 0.0 && refine(a, a + w)) return;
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

    // The one root in (lo, hi), where the Bernstein coefficients change sign once, by the
    // Illinois method. Only values above the rounding level of Horner's scheme move the
    // bracket, so the root stays inside it; a value at that level ends the search when the
    // bracket is narrower than kAccept (the root is then within it), else false is
    // returned and the caller halves the interval instead (as it does when the end values
    // do not confirm the sign change).
    bool refine(double lo, double hi) {
        double flo = horner(lo), fhi = horner(hi);
        if (std::fabs(flo) <= eval_noise_ || std::fabs(fhi) <= eval_noise_ || (flo > 0.0) == (fhi > 0.0))
            return false;
        int side = 0;
        for (int it = 0; it < 200; ++it) {
            double x = (lo * fhi - hi * flo) / (fhi - flo);
            if (!(x > lo && x < hi)) x = 0.5 * (lo + hi);
            if (!(x > lo && x < hi)) break;  // the bracket is two adjacent floats
            double fx = horner(x);
            if (std::fabs(fx) <= eval_noise_) {
                if (hi - lo > kAccept) return false;
                push(bisect(lo, hi, flo));
                return true;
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
        if (hi - lo > kAccept) return false;
        push(std::fabs(flo) <= std::fabs(fhi) ? lo : hi);
        return true;
    }

    // Bisection on the signs of Horner's values in [lo, hi] (f(lo) of sign flo) to adjacent
    // floats: a sign change of the evaluated polynomial, as close to the root as rounding
    // lets anything get.
    double bisect(double lo, double hi, double flo) const {
        for (int it = 0; it < 80; ++it) {
            double mid = 0.5 * (lo + hi);
            if (!(mid > lo && mid < hi)) break;
            double fm = horner(mid);
            if (fm == 0.0) return mid;
            if ((fm > 0.0) == (flo > 0.0))
                lo = mid;
            else
                hi = mid;
        }
        return 0.5 * (lo + hi);
    }

    // The point reported for an interval that is not halved further: a sign change of the
    // evaluated polynomial inside when its end values differ in sign, else the midpoint.
    double candidate(double lo, double hi) const {
        double flo = horner(lo), fhi = horner(hi);
        if (flo != 0.0 && fhi != 0.0 && (flo > 0.0) != (fhi > 0.0)) return bisect(lo, hi, flo);
        return 0.5 * (lo + hi);
    }

    const double* c_ = nullptr;
    std::size_t d_ = 0;
    double noise_ = 0.0;
    double eval_noise_ = 0.0;
    double* out_ = nullptr;
    std::size_t cap_ = 0;
    std::size_t count_ = 0;
    std::vector<double> work_;
    std::vector<double> tmp_;
};

}  // namespace quadtraj::roots
