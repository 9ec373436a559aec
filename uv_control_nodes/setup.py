from setuptools import find_packages, setup

package_name = "uv_control_nodes"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="uv-sim maintainers",
    maintainer_email="maintainers@uv-sim.example.org",
    description="Controllers, supervisor and thruster interpreter of the underwater vehicle graph.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "thruster_interpreter = uv_control_nodes.nodes.entry:thruster_interpreter",
            "command_player = uv_control_nodes.nodes.entry:command_player",
            "orientation_controller = uv_control_nodes.nodes.entry:orientation_controller",
            "position_controller = uv_control_nodes.nodes.entry:position_controller",
            "supervisor = uv_control_nodes.nodes.entry:supervisor",
            "teleop = uv_control_nodes.nodes.entry:teleop",
            "joy_evdev = uv_control_nodes.nodes.entry:joy_evdev",
            "keyboard_teleop = uv_control_nodes.nodes.entry:keyboard_teleop",
            "bottom_follower = uv_control_nodes.nodes.entry:bottom_follower",
            "alvin_autopilot = uv_control_nodes.nodes.entry:alvin_autopilot",
            "console = uv_control_nodes.tools.console:main",
            "batch = uv_control_nodes.tools.batch:main",
        ],
    },
)
