/*
 * What the FMI layers (fmi2_cs.c, fmi3/fmi3_cs.c) share and never differ in: numbers printed as Python's
 * repr() prints them (the messages of b2b_planetary/solvers/interface.py problem()), the FNV-1a hash of a
 * serialized FMU state and the resource folder from a resource location. Declared in fmu_model.h; compiled
 * into every FMU with either layer.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_model.h"

const char *fmu_repr_double(double x, char *buf, size_t size) {
    char tmp[48], digits[24];
    int nd = 0, ex = 0, neg = 0, p, i;
    if (size == 0) return buf;
    if (isnan(x)) {
        snprintf(buf, size, "nan");
        return buf;
    }
    if (isinf(x)) {
        snprintf(buf, size, x < 0 ? "-inf" : "inf");
        return buf;
    }
    if (x == 0.0) {
        snprintf(buf, size, signbit(x) ? "-0.0" : "0.0");
        return buf;
    }
    /* The shortest number of significant digits that reads back as x. */
    for (p = 1; p <= 17; p++) {
        snprintf(tmp, sizeof tmp, "%.*e", p - 1, x);
        if (strtod(tmp, NULL) == x) break;
    }
    /* tmp: [-]d[<point>ddd]e(+|-)XX, whatever the locale's decimal point is. */
    {
        const char *s = tmp;
        if (*s == '-') {
            neg = 1;
            s++;
        }
        for (; *s && *s != 'e' && *s != 'E'; s++)
            if (*s >= '0' && *s <= '9' && nd < (int)sizeof digits - 1) digits[nd++] = *s;
        if (*s) ex = atoi(s + 1);
    }
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    {
        char out[64];
        int o = 0;
        if (neg) out[o++] = '-';
        if (ex >= -4 && ex < 16) { /* fixed notation, as repr(): at least one digit after the point */
            int decpt = ex + 1;
            if (decpt <= 0) {
                out[o++] = '0';
                out[o++] = '.';
                for (i = 0; i < -decpt; i++) out[o++] = '0';
                for (i = 0; i < nd; i++) out[o++] = digits[i];
            } else if (decpt >= nd) {
                for (i = 0; i < nd; i++) out[o++] = digits[i];
                for (i = nd; i < decpt; i++) out[o++] = '0';
                out[o++] = '.';
                out[o++] = '0';
            } else {
                for (i = 0; i < decpt; i++) out[o++] = digits[i];
                out[o++] = '.';
                for (i = decpt; i < nd; i++) out[o++] = digits[i];
            }
            out[o] = '\0';
        } else {
            out[o++] = digits[0];
            if (nd > 1) {
                out[o++] = '.';
                for (i = 1; i < nd; i++) out[o++] = digits[i];
            }
            out[o] = '\0';
            snprintf(out + o, sizeof out - (size_t)o, "e%c%02d", ex < 0 ? '-' : '+', ex < 0 ? -ex : ex);
        }
        snprintf(buf, size, "%s", out);
    }
    return buf;
}

uint64_t fmu_fnv1a(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ull;
    size_t i;
    for (i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}

static int hexval(char h) {
    if (h >= '0' && h <= '9') return h - '0';
    if (h >= 'a' && h <= 'f') return h - 'a' + 10;
    if (h >= 'A' && h <= 'F') return h - 'A' + 10;
    return -1;
}

static int is_alpha(char ch) { return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z'); }

size_t fmu_resource_path(const char *location, char *out) {
    const char *p = location;
    char *o = out;
    int is_uri = strncmp(p, "file:", 5) == 0;
    size_t n;
    if (is_uri) p += 5;
    if (is_uri && p[0] == '/' && p[1] == '/') { /* an authority */
        p += 2;
        if (strncmp(p, "localhost/", 10) == 0) {
            p += 9;
        } else if (*p != '/') { /* file://host/share */
            *o++ = '/';
            *o++ = '/';
        }
    }
    for (; *p; p++) {
        int hi, lo;
        if (is_uri && p[0] == '%' && (hi = hexval(p[1])) >= 0 && (lo = hexval(p[2])) >= 0) {
            *o++ = (char)(hi * 16 + lo);
            p += 2;
        } else {
            *o++ = *p;
        }
    }
    *o = '\0';
    /* "/C:/dir" -> "C:/dir" (a Windows drive in a file URI) */
    if (is_uri && out[0] == '/' && is_alpha(out[1]) && out[2] == ':' &&
        (out[3] == '/' || out[3] == '\\' || out[3] == '\0'))
        memmove(out, out + 1, strlen(out));
    n = strlen(out);
    while (n > 1 && (out[n - 1] == '/' || out[n - 1] == '\\') && !(n == 3 && out[1] == ':')) out[--n] = '\0';
    return n;
}
