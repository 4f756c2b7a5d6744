# The I/O layer and the file formats without a device (labels io, formats): test_io (lib/io: the
# container, atomic files, the journal) and test_formats, which corrupts every byte of a small
# file of each format (.wlt and its journal, .sh, .miss) written by the format's own writer. Both
# link the I/O layer and the parsers alone (wl_link_formats).
wl_add_test(test_io SOURCES io/test_io.c LABELS io formats)
wl_link_formats(test_io)
wl_add_test(test_formats SOURCES formats/test_formats.c LABELS formats wlt TIMEOUT 300)
wl_link_formats(test_formats)
