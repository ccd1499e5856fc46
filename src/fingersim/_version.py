"""The installed fingersim's version (one place: modules import it from here, not from the
package, so that no module imports the package's face and the face imports nothing back)."""
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("fingersim")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.0.0+unknown"
