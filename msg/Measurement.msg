# One instrument reading taken at a probing pose (leaf_probe/Measure's answer): a spectrum or curve as x/y arrays with
# their units, named scalars (Fv/Fm, SPAD, a chlorophyll index, the integration time), and optionally the instrument's
# own raw file.
Header header                 # stamp: when the reading was taken
string instrument             # e.g. "sim_spectrometer", "MINI-PAM-II"
string x_name                 # e.g. "wavelength"
string x_unit                 # e.g. "nm"
float64[] x
string y_name                 # e.g. "reflectance"
string y_unit                 # e.g. "1" (dimensionless), "counts"
float64[] y                   # same length as x
string[] scalar_names
float64[] scalar_values       # same length as scalar_names
string[] scalar_units         # same length as scalar_names
string raw_file               # path of the instrument's raw file; "" = none
