"""ament_python package definition for slung_vision."""
from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'slung_vision'

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE_NAME]),
        ('share/' + PACKAGE_NAME, ['package.xml']),
        ('share/' + PACKAGE_NAME + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE_NAME + '/config/markers', glob('config/markers/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='slung-load tunnel lab maintainers',
    maintainer_email='maintainers@slung-load-tunnel-lab.org',
    description=('Swing angles tracked from tunnel video, a renderer with ground truth, '
                 'drag from trailing angle.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'vision = slung_sim.ros_common.launch:vision',
            'slung-track = slung_vision.tools.track_cli:main',
            'slung-render = slung_vision.tools.render_cli:main',
            'slung-drag = slung_vision.tools.drag_cli:main',
            'slung-calibrate = slung_vision.tools.calibrate_cli:main',
        ],
    },
)
