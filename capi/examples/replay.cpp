// replay.cpp: the C example in C++17, with the estimator behind an RAII
// wrapper: the handle is released however the scope is left, errors become
// exceptions that carry the library's message, and "no estimate yet" is an
// empty std::optional. Each update hands on the sample its outputs belong
// to: the sample itself, or for the fixed-lag smoother the one the lag
// back (none until the first has come out; the rest at the end, by flush).
//
//   replay_cpp METHOD [BANDWIDTH_HZ] < log.csv > forces.csv
//
// Same log format, output and exit status as replay.c.

#include <array>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "am.h"

namespace am {

// The status as an exception: what(), and the status itself for callers
// that treat some (AM_IRREGULAR_INTERVAL) as warnings.
class Error : public std::runtime_error {
  public:
    explicit Error(am_status status) : std::runtime_error(am_status_message(status)), status_(status) {}
    am_status status() const { return status_; }

  private:
    am_status status_;
};

struct Estimate {
    std::array<double, AM_PLANAR4_NF> force;
    double sigma_min;
};

// A sample handed on: its time, and its estimate if it has one.
struct Output {
    double t;
    std::optional<Estimate> estimate;
};

// One planar4 estimator, owned: released by the destructor, movable, not copyable.
class Planar4Estimator {
  public:
    Planar4Estimator(am_method method, double bandwidth_hz, const double *parameters = nullptr) {
        am_planar4_estimator *raw = nullptr;
        if (am_status s = am_planar4_estimator_new(method, parameters, bandwidth_hz, &raw); s != AM_OK) {
            throw Error(s);
        }
        handle_.reset(raw);
    }

    std::optional<Output> update(double t, const std::array<double, AM_PLANAR4_NQ> &q,
                                 const std::array<double, AM_PLANAR4_NV> &v,
                                 const std::array<double, AM_PLANAR4_NU> &u) {
        Estimate e{};
        int has = 0;
        if (am_status s = am_planar4_estimator_update(handle_.get(), t, q.data(), v.data(), u.data(), e.force.data(),
                                                      &e.sigma_min, &has);
            s != AM_OK) {
            throw Error(s);
        }
        double out_t = 0.0;
        if (am_status s = am_planar4_estimator_output_time(handle_.get(), &out_t); s != AM_OK) {
            throw Error(s);
        }
        if (out_t != out_t) {  // NaN: nothing has come out yet
            return std::nullopt;
        }
        return Output{out_t, has ? std::optional<Estimate>(e) : std::nullopt};
    }

    // At the end of a log: the next sample still held, if any.
    std::optional<Output> flush() {
        Estimate e{};
        double t = 0.0;
        int has = 0, held = 0;
        if (am_status s = am_planar4_estimator_flush(handle_.get(), &t, e.force.data(), &e.sigma_min, &has, &held);
            s != AM_OK) {
            throw Error(s);
        }
        if (!held) {
            return std::nullopt;
        }
        return Output{t, has ? std::optional<Estimate>(e) : std::nullopt};
    }

    void reset() {
        if (am_status s = am_planar4_estimator_reset(handle_.get()); s != AM_OK) {
            throw Error(s);
        }
    }

  private:
    struct Free {
        void operator()(am_planar4_estimator *e) const { am_planar4_estimator_free(e); }
    };
    std::unique_ptr<am_planar4_estimator, Free> handle_;
};

}  // namespace am

namespace {

std::vector<std::string> split(const std::string &line) {
    std::vector<std::string> fields;
    std::string field;
    std::istringstream in(line);
    while (std::getline(in, field, ',')) {
        if (!field.empty() && field.back() == '\r') {
            field.pop_back();
        }
        fields.push_back(field);
    }
    return fields;
}

int find(const std::vector<std::string> &header, const char *name) {
    for (size_t i = 0; i < header.size(); i++) {
        if (header[i] == name) {
            return static_cast<int>(i);
        }
    }
    throw std::runtime_error(std::string("the log has no column ") + name);
}

double number(const std::vector<std::string> &fields, int column) {
    if (column >= static_cast<int>(fields.size())) {
        throw std::runtime_error("a row is short");
    }
    char *end = nullptr;
    const char *text = fields[column].c_str();
    double value = std::strtod(text, &end);
    if (end == text || *end != '\0') {
        throw std::runtime_error("not a number: " + fields[column]);
    }
    return value;
}

void print(const am::Output &o) {
    if (o.estimate) {
        std::printf("%.17g,%.17g,%.17g,%.17g\n", o.t, o.estimate->force[0], o.estimate->force[1], o.estimate->sigma_min);
    } else {
        std::printf("%.17g,NaN,NaN,NaN\n", o.t);
    }
}

}  // namespace

int main(int argc, char **argv) {
    const std::array<std::string, 8> methods = {"static",   "dynamic", "dynamic-filtered", "momentum",
                                                "arm-only", "weighted", "kalman",          "fixed-lag"};
    if (argc < 2 || argc > 3) {
        std::cerr << "usage: " << argv[0] << " METHOD [BANDWIDTH_HZ] < log.csv > forces.csv\n";
        return 2;
    }
    int method = -1;
    for (size_t i = 0; i < methods.size(); i++) {
        if (methods[i] == argv[1]) {
            method = static_cast<int>(i);
        }
    }
    double bandwidth = argc == 3 ? std::strtod(argv[2], nullptr) : 10.0;
    try {
        if (method < 0) {
            throw std::runtime_error(std::string("unknown method ") + argv[1]);
        }
        am::Planar4Estimator estimator(static_cast<am_method>(method), bandwidth);
        std::string line;
        if (!std::getline(std::cin, line)) {
            throw std::runtime_error("the log is empty");
        }
        const auto header = split(line);
        const int t_col = find(header, "t");
        std::array<int, AM_PLANAR4_NQ> q_col{};
        std::array<int, AM_PLANAR4_NV> v_col{};
        std::array<int, AM_PLANAR4_NU> u_col{};
        for (size_t i = 0; i < q_col.size(); i++) q_col[i] = find(header, am_planar4_coordinate_name(i));
        for (size_t i = 0; i < v_col.size(); i++) v_col[i] = find(header, am_planar4_velocity_name(i));
        for (size_t i = 0; i < u_col.size(); i++) u_col[i] = find(header, am_planar4_input_name(i));
        std::printf("t,fx,fy,sigma_min\n");
        for (long line_number = 2; std::getline(std::cin, line); line_number++) {
            const auto fields = split(line);
            std::array<double, AM_PLANAR4_NQ> q{};
            std::array<double, AM_PLANAR4_NV> v{};
            std::array<double, AM_PLANAR4_NU> u{};
            const double t = number(fields, t_col);
            for (size_t i = 0; i < q.size(); i++) q[i] = number(fields, q_col[i]);
            for (size_t i = 0; i < v.size(); i++) v[i] = number(fields, v_col[i]);
            for (size_t i = 0; i < u.size(); i++) u[i] = number(fields, u_col[i]);
            try {
                if (auto o = estimator.update(t, q, v, u)) {
                    print(*o);
                }
            } catch (const am::Error &e) {
                if (e.status() != AM_IRREGULAR_INTERVAL) {
                    std::cerr << "line " << line_number << ": " << e.what() << "\n";
                    return 1;
                }
                std::cerr << "line " << line_number << ": warning: " << e.what() << "\n";
                std::printf("%.17g,NaN,NaN,NaN\n", t);
            }
        }
        while (auto o = estimator.flush()) {
            print(*o);
        }
    } catch (const std::exception &e) {
        std::cerr << e.what() << "\n";
        return 2;
    }
    return 0;
}
