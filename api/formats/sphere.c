/* sphere.c — the ART sphere shared by the writer and the readers: the angle
 * mapping of interchange.h and the sphere's storage. */
#include "api/formats/interchange.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define D2R (M_PI / 180.0)

void fmt_art_from_frame(double az_deg, double el_deg, double *theta_deg, double *phi_deg)
{
    double ce = cos(el_deg * D2R), se = sin(el_deg * D2R), ca = cos(az_deg * D2R), sa = sin(az_deg * D2R);
    double fwd = -ce * ca, stb = ce * sa, down = se;
    double c = fwd > 1 ? 1 : fwd < -1 ? -1 : fwd;
    *theta_deg = acos(c) / D2R;
    /* on the nose-tail axis PHI is undefined: 0 */
    *phi_deg = (fabs(stb) < 1e-12 && fabs(down) < 1e-12) ? 0.0 : atan2(stb, down) / D2R;
}

void fmt_frame_from_art(double theta_deg, double phi_deg, double *az_deg, double *el_deg)
{
    double st = sin(theta_deg * D2R), ct = cos(theta_deg * D2R);
    double x = -ct, y = st * sin(phi_deg * D2R), down = st * cos(phi_deg * D2R);
    double s = down > 1 ? 1 : down < -1 ? -1 : down;
    *el_deg = asin(s) / D2R;
    double a = (fabs(x) < 1e-12 && fabs(y) < 1e-12) ? 0.0 : atan2(y, x) / D2R;
    *az_deg = a < 0 ? a + 360.0 : a;
}

void fmt_sphere_free(fmt_sphere *s)
{
    free(s->phi);
    free(s->level_db);
    json_decref(s->meta);
    memset(s, 0, sizeof *s);
}
