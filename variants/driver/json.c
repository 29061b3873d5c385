#include "json.h"

#include "core/effects.h"

#include <math.h>

void sph_json_string(FILE *out, const char *text)
{
    if (!text) {
        fputs("null", out);
        return;
    }
    fputc('"', out);
    for (const unsigned char *c = (const unsigned char *)text; *c; ++c) {
        if (*c == '"' || *c == '\\')
            fprintf(out, "\\%c", *c);
        else if (*c < 0x20)
            fprintf(out, "\\u%04x", *c);
        else
            fputc(*c, out);
    }
    fputc('"', out);
}

void sph_json_number(FILE *out, double value)
{
    if (isfinite(value))
        fprintf(out, "%.17g", value);
    else
        fputs("null", out);
}

static void key(FILE *out, const char *name)
{
    sph_json_string(out, name);
    fputs(": ", out);
}

void sph_json_number_field(FILE *out, const char *name, double value, int last)
{
    key(out, name);
    sph_json_number(out, value);
    fputs(last ? "" : ", ", out);
}

void sph_json_string_field(FILE *out, const char *name, const char *text, int last)
{
    key(out, name);
    sph_json_string(out, text);
    fputs(last ? "" : ", ", out);
}

void sph_json_bool_field(FILE *out, const char *name, int value, int last)
{
    key(out, name);
    fputs(value ? "true" : "false", out);
    fputs(last ? "" : ", ", out);
}

void sph_json_effects(FILE *out, unsigned effects)
{
    fputs("[", out);
    const char *separator = "";
    for (unsigned bit = 1; bit <= SPH_KNOWN_EFFECTS; bit <<= 1) {
        if (effects & bit) {
            fputs(separator, out);
            sph_json_string(out, sph_effect_name(bit));
            separator = ", ";
        }
    }
    fputs("]", out);
}
