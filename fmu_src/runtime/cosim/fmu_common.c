/*
 * Layer: the Co-Simulation core's helpers (declared in fmu_model.h), for the core, the FMI layers and the
 * glue alike: numbers printed as Python's repr() prints them (the messages of b2b_planetary/solvers/interface.py
 * problem()), the FNV-1a hash of a serialized FMU state, the resource folder from a resource location and a
 * resource file read whole. May use: the C library (and the Windows API to open a UTF-8 path).
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#endif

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

/* A file by its UTF-8 path (on Windows through the wide-character API). */
static FILE *open_binary(const char *path) {
#ifdef _WIN32
    wchar_t w[4096];
    if (MultiByteToWideChar(CP_UTF8, 0, path, -1, w, (int)(sizeof w / sizeof w[0])) > 0) return _wfopen(w, L"rb");
#endif
    return fopen(path, "rb");
}

unsigned char *fmu_read_file(FmuContext *c, const char *path, size_t pad, size_t *size, int *why) {
    FILE *f = open_binary(path);
    long n;
    unsigned char *buf;
    *size = 0;
    if (f == NULL) {
        *why = FMU_FILE_UNOPENED;
        return NULL;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        *why = FMU_FILE_UNREADABLE;
        return NULL;
    }
    *size = (size_t)n;
    buf = fmu_alloc(c, (size_t)n + pad);
    if (buf == NULL) {
        fclose(f);
        *why = FMU_FILE_NO_MEMORY;
        return NULL;
    }
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) {
        fclose(f);
        fmu_free(c, buf);
        *why = FMU_FILE_UNREADABLE;
        return NULL;
    }
    fclose(f);
    return buf;
}
